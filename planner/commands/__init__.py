"""Subcommands that live in their own modules (see planner/cli.py)."""
