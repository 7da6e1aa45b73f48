"""The package's shape: every module imports on its own, the top-level parts import each
other without a cycle (lazy imports inside functions count too), geometry reads no files."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "bpcsp"


def _module_of(path: Path) -> str:
    """The dotted name of a file of bpcsp (a package by its own name)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> list[str]:
    """Dotted names of every module of bpcsp."""
    return [_module_of(p) for p in sorted(PKG.rglob("*.py"))]


def _part(module: str) -> str:
    """The top-level part of a dotted module name: bpcsp.engine._sense -> engine."""
    bits = module.split(".")
    return bits[1] if len(bits) > 1 else ""


def _imported(path: Path, module: str) -> set[str]:
    """Dotted names of the bpcsp modules (or module attributes) a file imports, anywhere
    in it: module level, inside functions, under ``if TYPE_CHECKING``."""
    is_pkg = path.name == "__init__.py"
    package = module.split(".") if is_pkg else module.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "bpcsp")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                if len(base) < 1:
                    raise AssertionError(f"{path}: relative import above the package")
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.split(".")[0] != "bpcsp":
                continue
            if name == "bpcsp" or not node.module and node.level:
                # from bpcsp import engine / from . import x: each name may be a module
                out.update(f"{name}.{a.name}" for a in node.names)
            else:
                out.add(name)
    return out


def _graph() -> dict[str, set[str]]:
    """part -> parts it imports (bpcsp/__init__.py and __main__.py left out: the root
    re-exports the public names of every part)."""
    g: dict[str, set[str]] = {}
    for path in sorted(PKG.rglob("*.py")):
        module = _module_of(path)
        me = _part(module)
        if me in ("", "__main__"):
            continue
        g.setdefault(me, set())
        for name in _imported(path, module):
            other = _part(name)
            if other and other != me:
                g[me].add(other)
                g.setdefault(other, set())
    return g


def _cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One import cycle between parts, or None (depth-first search, colours)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(v):
        state[v] = 1
        stack.append(v)
        for w in sorted(g[v]):
            if state.get(w) == 1:
                return stack[stack.index(w):] + [w]
            if w not in state:
                found = visit(w)
                if found:
                    return found
        stack.pop()
        state[v] = 2
        return None

    for v in sorted(g):
        if v not in state:
            found = visit(v)
            if found:
                return found
    return None


def _env():
    return {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HOME": str(Path.home())}


def test_every_module_imports_in_a_fresh_interpreter():
    # the __main__ modules run the command line when imported: see test_main_modules_run
    mods = [m for m in _modules() if not m.endswith("__main__")]
    assert len(mods) > 40 and "bpcsp.engine._sense" in mods and "bpcsp.cli.detect" in mods
    code = ("import importlib, sys\n"
            "bad = []\n"
            "for m in sys.argv[1:]:\n"
            "    try:\n"
            "        importlib.import_module(m)\n"
            "    except Exception as exc:\n"
            "        bad.append(f'{m}: {type(exc).__name__}: {exc}')\n"
            "print('\\n'.join(bad))\n"
            "sys.exit(1 if bad else 0)\n")
    proc = subprocess.run([sys.executable, "-W", "error", "-c", code, *mods], cwd=ROOT,
                          capture_output=True, text=True, timeout=300, env=_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]


@pytest.mark.parametrize("module", ["bpcsp", "bpcsp.cli"])
def test_main_modules_run(module):
    proc = subprocess.run([sys.executable, "-m", module, "--help"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, env=_env())
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "detect" in proc.stdout and "search" in proc.stdout


@pytest.mark.parametrize("module", ["bpcsp.geometry", "bpcsp.io", "bpcsp.detectors"])
def test_each_part_imports_first(module):
    # a part imported before anything else: an import cycle through it would break here
    proc = subprocess.run([sys.executable, "-c", f"import {module}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, env=_env())
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_no_import_cycle_between_parts():
    g = _graph()
    for part in ("geometry", "io", "model", "features", "engine", "constraints", "detectors",
                 "search", "synth", "evaluate", "cli", "errors", "units"):
        assert part in g, part
    assert _cycle(g) is None, " -> ".join(_cycle(g))


#: Layers (DESIGN.md §1, docs/architecture.md): a part imports only parts of a lower rank.
RANK = {"errors": 0, "units": 1, "_files": 1, "geometry": 2, "io": 3, "model": 4, "features": 4,
        "engine": 5, "synth": 5, "constraints": 6, "detectors": 7, "search": 8, "stream": 9,
        "evaluate": 10, "cli": 11}


def test_imports_only_go_down():
    g = _graph()
    # a new part that imports no other part (a standard-library helper) sits at the bottom
    rank = {**{p: -1 for p in g if not g[p]}, **RANK}
    unknown = sorted(set(g) - set(rank))
    assert not unknown, f"new part(s) {unknown}: give them a layer in RANK and the docs"
    up = [f"{a} -> {b}" for a in sorted(g) for b in sorted(g[a]) if rank[b] >= rank[a]]
    assert not up, up


def test_the_cycle_finder_finds_cycles():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_relative_imports_resolve(tmp_path):
    # from ..io import x in bpcsp/geometry/_camera.py is bpcsp.io; from . import y in a
    # package __init__ is the package's own module y
    f = tmp_path / "_camera.py"
    f.write_text("from ..io import load_yaml\nfrom . import _pose\n"
                 "def g():\n    import bpcsp.errors\n    from bpcsp import units\n")
    assert _imported(f, "bpcsp.geometry._camera") == {
        "bpcsp.io", "bpcsp.geometry._pose", "bpcsp.errors", "bpcsp.units"}
    init = tmp_path / "__init__.py"
    init.write_text("from ._frames import FrameTree\nfrom .. import io\n")
    assert _imported(init, "bpcsp.geometry") == {"bpcsp.geometry._frames", "bpcsp.io"}


def test_geometry_imports_nothing_from_io():
    bad = []
    for path in sorted((PKG / "geometry").rglob("*.py")):
        module = _module_of(path)
        bad += [f"{path.name}: {n}" for n in _imported(path, module) if _part(n) == "io"]
    assert not bad, bad


def test_lower_parts_never_import_the_top():
    # synth and evaluate never import cli (nor does anything below them)
    g = _graph()
    for part, deps in g.items():
        if part != "cli":
            assert "cli" not in deps, part
