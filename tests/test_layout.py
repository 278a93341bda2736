"""The tree as a newcomer reads it: ftlog/converters and ftlog/blueprints real folders, no import cycle."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

from .conftest import ROOT

PACKAGES = {"ftlog": ROOT / "ftlog"}  # converters/ and blueprints/ at the top are links into it
HEAVY = ("rerun", "mujoco", "sklearn", "ruptures", "scipy", "skops", "pyarrow", "pandas", "rosbags", "mcap")


def _imports_from(tree: Path, cwd: Path) -> str:
    script = "import ftlog.converters as c, ftlog.blueprints as b; print(c.__file__, b.__file__)"
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, cwd=cwd, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_a_bare_checkout_imports_its_own_converters_and_blueprints(tmp_path: Path) -> None:
    found = _imports_from(ROOT, tmp_path).split()
    assert all(Path(f).resolve().is_relative_to(ROOT) for f in found), found
    copy = tmp_path / "second-checkout"
    for name in ("ftlog", "converters", "blueprints"):
        shutil.copytree(ROOT / name, copy / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
    found = _imports_from(copy, tmp_path).split()  # the first tree's editable install stays out of it
    assert all(Path(f).resolve().is_relative_to(copy) for f in found), found


def _modules() -> dict[str, Path]:
    found = {}
    for package, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            parts = path.relative_to(folder).with_suffix("").parts
            found[".".join([package, *(p for p in parts if p != "__init__")])] = path
    return found


def import_graph(*, inside_functions: bool = False) -> dict[str, set[str]]:
    """Return ftlog's import edges between its own modules (module level, or everywhere)."""
    modules = _modules()
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        nodes = list(ast.walk(tree)) if inside_functions else tree.body
        for node in nodes:
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                    base = ".".join(
                        parts[: len(parts) - node.level + 1] + ([node.module] if node.module else [])
                    )
                targets = [base, *(f"{base}.{a.name}" for a in node.names)]
            for named in targets:
                target = named
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name and not name.startswith(target + "."):
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Return the strongly connected groups of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_import_graph_has_no_cycles() -> None:
    assert len(import_graph()) > 40
    assert cycles(import_graph()) == []
    assert cycles(import_graph(inside_functions=True)) == []


def test_importing_the_cli_loads_no_heavy_package() -> None:
    script = "import sys, ftlog.cli; print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    loaded = set(done.stdout.split())
    assert "click" in loaded
    assert loaded.isdisjoint(HEAVY), sorted(loaded & set(HEAVY))


def test_no_module_is_past_the_size_guide() -> None:
    sizes = {name: len(path.read_text().splitlines()) for name, path in _modules().items()}
    assert max(sizes.values()) <= 420, sorted(sizes.items(), key=lambda kv: -kv[1])[:3]


def test_the_package_root_keeps_a_handful_of_modules() -> None:
    root = sorted(p.name for p in (ROOT / "ftlog").glob("*.py"))
    assert len(root) <= 8, root
    stages = {p.name for p in (ROOT / "ftlog").iterdir() if (p / "__init__.py").is_file()}
    expected = {"core", "converters", "inputs", "store", "batch", "analysis", "sim", "view", "export", "cli"}
    assert expected <= stages


def test_the_tests_mirror_the_stages() -> None:
    stages = {p.name for p in (ROOT / "ftlog").iterdir() if (p / "__init__.py").is_file()} - {"blueprints"}
    folders = {p.name for p in (ROOT / "tests").iterdir() if (p / "__init__.py").is_file()}
    assert stages <= folders, sorted(stages - folders)  # tests/<stage>/ for each ftlog/<stage>/
    assert {"corpus", "hostile"} <= folders  # the behaviour suites, beside
    for stage in stages:
        assert list((ROOT / "tests" / stage).glob("test_*.py")), stage
