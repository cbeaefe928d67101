"""`python -m sitl`: see sitl.cli."""
import sys

from .cli import main

sys.exit(main())
