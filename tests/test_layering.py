"""The layering of docs/ARCHITECTURE.md as a test: imports point one way.

``evaluation -> calibration -> controller -> delta`` and ``sim -> delta``;
controller and calibration never import sim; only sim imports pybullet (only
evaluation imports rerun); delta imports no other package of the project.
Every import of every module is read with :mod:`ast`, including the ones
inside functions (a late import is still a dependency).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Which project packages each package may import (besides itself).
ALLOWED = {
    "delta": set(),
    "controller": {"delta"},
    "calibration": {"controller", "delta"},
    "sim": {"delta"},
    "evaluation": {"calibration", "controller", "delta", "sim"},
}
#: Third-party packages confined to one project package (a pure core, an impure shell).
CONFINED = {"pybullet": "sim", "rerun": "evaluation"}


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path``, function-local ones too."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the module's package
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.append((node.lineno, name))
    return out


def violations(files: list[Path], confined: dict[str, str] = CONFINED) -> list[str]:
    """One line per forbidden import among ``files`` (paths under :data:`ROOT`).

    ``confined`` maps a third-party package to the one project package that
    may import it.
    """
    bad = []
    for path in files:
        owner = path.relative_to(ROOT).parts[0]
        for line, name in imported_modules(path):
            top = name.split(".")[0]
            where = f"{path.relative_to(ROOT)}:{line} imports {name}"
            if top in ALLOWED and top != owner and owner in ALLOWED and top not in ALLOWED[owner]:
                allowed = sorted(ALLOWED[owner]) or "no other project package"
                bad.append(f"{where}: {owner}/ may import only {allowed}")
            if top in confined and owner != confined[top]:
                bad.append(f"{where}: only {confined[top]}/ may import {top}")
    return bad


def project_files(*tops: str) -> list[Path]:
    return sorted(p for top in tops for p in (ROOT / top).rglob("*.py"))


def test_packages_import_only_the_layers_below():
    files = project_files(*ALLOWED)
    assert len(files) > 50  # the walk found the packages
    bad = violations(files)
    assert not bad, "forbidden imports:\n" + "\n".join(bad)


def test_tests_and_benchmarks_reach_pybullet_through_sim():
    """Through ``sim._pybullet``, which silences its banner (tests may read Rerun files back)."""
    bad = violations(project_files("tests", "benchmarks"), {"pybullet": "sim"})
    assert not bad, "forbidden imports:\n" + "\n".join(bad)


@pytest.mark.parametrize(("owner", "source", "needle"), [
    ("controller", "from sim.world import World\n", "controller/ may import only ['delta']"),
    ("calibration", "def f():\n    import sim.render\n", "calibration/ may import only"),
    ("delta", "from calibration import model\n", "delta/ may import only no other project package"),
    ("controller", "import pybullet as pb\n", "only sim/ may import pybullet"),
])
def test_a_forbidden_import_is_reported(tmp_path, monkeypatch, owner, source, needle):
    """The checker itself: a planted import (top level or inside a function) is caught."""
    monkeypatch.setattr(f"{__name__}.ROOT", tmp_path)
    (tmp_path / owner).mkdir()
    planted = tmp_path / owner / "planted.py"
    planted.write_text(source)
    found = violations([planted])
    assert len(found) == 1 and needle in found[0], found
