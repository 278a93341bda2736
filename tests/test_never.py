"""The never-list: imports between stages that must not exist, checked over every module's imports."""

from __future__ import annotations

import ast

from .test_layout import _modules

CORE = ("ftlog.core", "ftlog.errors")
# (who, what it never imports, why)
NEVER: list[tuple[tuple[str, ...], tuple[str, ...], str]] = [
    (
        CORE,
        ("ftlog.converters", "ftlog.inputs", "ftlog.store", "ftlog.batch", "ftlog.analysis", "ftlog.sim",
         "ftlog.view", "ftlog.blueprints", "ftlog.export", "ftlog.cli", "ftlog.api", "rerun", "mujoco"),
        "the core (schema, units, time, pose, geometry) stands on nothing above it",
    ),
    (
        ("ftlog.converters",),
        ("ftlog.inputs", "ftlog.store", "ftlog.batch", "ftlog.analysis", "ftlog.sim", "ftlog.view",
         "ftlog.blueprints", "ftlog.export", "ftlog.cli", "rerun", "mujoco"),
        "a converter reads one file into trials, nothing more",
    ),
    (
        ("ftlog.sim",),
        ("rerun", "ftlog.view", "ftlog.blueprints"),
        "the simulator draws nothing: its trials and episodes are logged by the view",
    ),
    (
        ("ftlog.analysis", "ftlog.store", "ftlog.inputs"),
        ("ftlog.view", "ftlog.blueprints", "ftlog.sim", "rerun", "mujoco"),
        "reading, storing and analysing a trial needs no viewer and no simulator (peg geometry is core)",
    ),
    (
        ("ftlog.blueprints",),
        ("ftlog.converters", "ftlog.inputs", "ftlog.store", "ftlog.batch", "ftlog.analysis", "ftlog.sim"),
        "a layout names entity paths; it reads nothing",
    ),
]  # fmt: skip
# (module, what it may import although its stage never does): why
ALLOWED = {
    ("ftlog.converters.parquet", "ftlog.store.trialfile"): "ftlog's own trial files, read back verified"
}
MUJOCO_MAY = ("ftlog.sim", "ftlog.batch", "ftlog.cli", "ftlog.view.compare")  # replay recordings step it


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
        and not any(module == m and _under(target, (t,)) for m, t in ALLOWED)
    ]  # fmt: skip
    assert broken == []


def test_only_the_simulator_and_its_callers_import_mujoco() -> None:
    imports = _imports()
    broken = [m for m, ts in imports.items() if "mujoco" in ts and not _under(m, MUJOCO_MAY)]
    assert broken == []
    assert any(
        "mujoco" in ts for m, ts in imports.items() if _under(m, ("ftlog.sim",))
    )  # the rule sees imports


def test_the_never_list_names_stages_that_exist() -> None:
    modules = _modules()
    named = {p for _, never, _ in NEVER for p in never if p.startswith("ftlog")} | set(CORE)
    assert all(any(_under(m, (p,)) for m in modules) for p in named), sorted(named)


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
