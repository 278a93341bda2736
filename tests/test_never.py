"""The never-list: imports between stages that must not exist, checked over every module's imports."""

from __future__ import annotations

import ast

from .test_layout import _modules

CORE = ("ftlog.schema", "ftlog.units", "ftlog.timebase", "ftlog.pose", "ftlog.geometry", "ftlog.errors",
        "ftlog.vocab", "ftlog.names")  # fmt: skip
ABOVE_CORE = ("ftlog.converters", "ftlog.inputs", "ftlog.folders", "ftlog.dataset", "ftlog.batch",
              "ftlog.sim", "ftlog.recording", "ftlog.cli", "rerun", "mujoco")  # fmt: skip
# (who, what it never imports, why)
NEVER: list[tuple[tuple[str, ...], tuple[str, ...], str]] = [
    (
        ("ftlog.sim",),
        ("rerun", "ftlog.recording", "ftlog.viewer", "ftlog.blueprints", "ftlog.notebook"),
        "the simulator draws nothing: its trials are logged by the view",
    ),
    (
        ("ftlog.labels", "ftlog.recording", "ftlog.segment", "ftlog.features", "ftlog.classify"),
        ("ftlog.sim",),
        "peg geometry is core (ftlog.geometry): reading and viewing a trial needs no simulator",
    ),
    (
        ("ftlog.converters",),
        (
            "ftlog.cli",
            "ftlog.sim",
            "ftlog.recording",
            "ftlog.batch",
            "ftlog.inputs",
            "ftlog.dataset",
            "rerun",
        ),
        "a converter reads one file into trials, nothing more",
    ),
    (CORE, ABOVE_CORE, "the core (schema, units, time, pose, geometry) stands on nothing above it"),
]


def _imports() -> dict[str, set[str]]:
    """Return every name each module imports (its own and others', in functions too), fully qualified."""
    found: dict[str, set[str]] = {}
    for name, path in _modules().items():
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                    base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
                names.add(base)
                names.update(f"{base}.{a.name}" for a in node.names)
        found[name] = names
    return found


def _under(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def test_no_stage_imports_what_it_never_should() -> None:
    imports = _imports()
    broken = [
        f"{module} imports {target}: {why}"
        for who, never, why in NEVER
        for module, targets in imports.items()
        if _under(module, who)
        for target in sorted(targets)
        if _under(target, never) and not _under(target, who)
    ]
    assert broken == []


def test_the_library_never_imports_the_command_line() -> None:
    imports = _imports()
    broken = [
        f"{m} imports {t}" for m, ts in imports.items() if not _under(m, ("ftlog.cli", "ftlog.__main__"))
        for t in sorted(ts) if _under(t, ("ftlog.cli", "click"))
    ]  # fmt: skip
    assert broken == []


def test_no_module_imports_another_modules_private_name() -> None:
    modules = _modules()
    broken = []
    for module, targets in _imports().items():
        for target in targets:
            owner, _, last = target.rpartition(".")
            if owner in modules and owner != module and last.startswith("_") and not last.startswith("__"):
                broken.append(f"{module} imports {target}")
    assert sorted(broken) == []
