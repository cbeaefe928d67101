"""The one rule: `planner` and `sitl` never import each other; they meet only
on the wire. Checked on the source, so a stray import anywhere fails."""
from __future__ import annotations

import ast

import pytest

from .support import ROOT


def _imports(package: str) -> set[tuple[str, str]]:
    found = set()
    for path in (ROOT / package).rglob("*.py"):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found |= {(str(path.relative_to(ROOT)), a.name.split(".")[0]) for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add((str(path.relative_to(ROOT)), node.module.split(".")[0]))
    return found


@pytest.mark.parametrize("package, forbidden", [("planner", "sitl"), ("sitl", "planner")])
def test_packages_never_import_each_other(package, forbidden):
    imports = _imports(package)
    assert imports, f"no imports found under {package}/: the check itself is broken"
    offenders = sorted(f for f, mod in imports if mod == forbidden)
    assert offenders == [], f"{package} imports {forbidden} in {offenders}"
