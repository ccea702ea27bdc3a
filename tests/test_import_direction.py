"""Imports go one way: uav_lab -> sitl -> uav_tracker. The onboard package ships without the others."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_ONBOARD_WITHOUT_SIM = textwrap.dedent(
    """
    import importlib, importlib.abc, pkgutil, sys

    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("sitl", "uav_lab"):
                raise ModuleNotFoundError(f"blocked: {name}", name=name)
            return None

    sys.meta_path.insert(0, Block())
    import uav_tracker
    names = [m.name for m in pkgutil.walk_packages(uav_tracker.__path__, "uav_tracker.")]
    names = [n for n in names if not n.endswith("__main__")]  # it would run the CLI
    for name in names:
        importlib.import_module(name)
    from uav_tracker.cli import build_parser
    commands = sorted(build_parser()._subparsers._group_actions[0].choices)
    print(len(names), " ".join(commands))
    """
)


def test_every_onboard_module_imports_with_the_simulator_unimportable():
    r = subprocess.run([sys.executable, "-c", _ONBOARD_WITHOUT_SIM], capture_output=True, text=True, timeout=120,
                       cwd=REPO)
    assert r.returncode == 0, r.stderr[-3000:]
    count, *commands = r.stdout.split()
    assert int(count) > 30  # every module was walked, not just the package
    # The onboard commands are there; the lab's (which need the simulator) are left out, not broken.
    assert {"run", "log", "replay-log", "bench"} <= set(commands)
    assert not {"sitl", "replay", "scene", "train"} & set(commands)


def _imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


def test_no_module_imports_against_the_direction_not_even_lazily():
    forbidden = {"uav_tracker": {"sitl", "uav_lab"}, "sitl": {"uav_lab"}}
    bad = []
    for package, banned in forbidden.items():
        for path in sorted((REPO / package).rglob("*.py")):
            hit = _imported_roots(path) & banned
            if hit:
                bad.append(f"{path.relative_to(REPO)} imports {sorted(hit)}")
    assert not bad, "\n".join(bad)


def test_only_the_link_modules_import_pymavlink():
    users = sorted(
        str(p.relative_to(REPO))
        for package in ("uav_tracker", "sitl", "uav_lab")
        for p in (REPO / package).rglob("*.py")
        if "pymavlink" in _imported_roots(p)
    )
    assert users == ["sitl/mav.py", "uav_tracker/link/wire.py"], users
