"""Module paths of earlier releases (`ftlog.scaling`, `ftlog.converters.csvsniff`, …), deprecated.

Each old path imports its module's new place with a DeprecationWarning, for one release: model
files and notebooks name the old paths. Modules that became packages (`ftlog.batch`,
`ftlog.inputs`, `ftlog.export`, `ftlog.converters.csv`) answer their old names the same way.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable, Sequence
from importlib import import_module
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import TYPE_CHECKING, cast

if TYPE_CHECKING:
    from importlib.abc import Loader

# old module -> its place now (removed in the release after 0.1)
MOVED: dict[str, str] = {
    "ftlog.arrow": "ftlog.core.arrow",
    "ftlog.atomic": "ftlog.store.atomic",
    "ftlog.classify": "ftlog.analysis.classify",
    "ftlog.cluster": "ftlog.batch.cluster",
    "ftlog.compare": "ftlog.view.compare",
    "ftlog.converters.bagsession": "ftlog.converters.bags.session",
    "ftlog.converters.bagsplit": "ftlog.converters.bags.split",
    "ftlog.converters.bagstreams": "ftlog.converters.bags.streams",
    "ftlog.converters.bagtrials": "ftlog.converters.bags.trials",
    "ftlog.converters.csvlayout": "ftlog.converters.csv.layout",
    "ftlog.converters.csvplan": "ftlog.converters.csv.plan",
    "ftlog.converters.csvsniff": "ftlog.converters.csv.sniff",
    "ftlog.converters.csvtable": "ftlog.converters.csv.table",
    "ftlog.converters.csvtrials": "ftlog.converters.csv.trials",
    "ftlog.converters.csvvalues": "ftlog.converters.csv.values",
    "ftlog.converters.db3": "ftlog.converters.bags.backends.db3",
    "ftlog.converters.gathers": "ftlog.converters.bags.backends.gathers",
    "ftlog.converters.inflate": "ftlog.converters.bags.backends.inflate",
    "ftlog.converters.mcapbulk": "ftlog.converters.bags.backends.mcapbulk",
    "ftlog.converters.mcapfile": "ftlog.converters.bags.backends.mcapfile",
    "ftlog.converters.mcapscan": "ftlog.converters.bags.backends.mcapscan",
    "ftlog.converters.msglayout": "ftlog.converters.bags.layout",
    "ftlog.converters.recordings": "ftlog.converters.bags.recordings",
    "ftlog.converters.ros1bulk": "ftlog.converters.bags.backends.ros1",
    "ftlog.converters.rosbag": "ftlog.converters.bags.reader",
    "ftlog.converters.rosbagsreader": "ftlog.converters.bags.backends.anyreader",
    "ftlog.converters.sqlitepages": "ftlog.converters.bags.backends.sqlitepages",
    "ftlog.converters.typebook": "ftlog.converters.bags.typebook",
    "ftlog.dataset": "ftlog.store.dataset",
    "ftlog.entities": "ftlog.view.entities",
    "ftlog.episodes": "ftlog.view.episode",
    "ftlog.experiment": "ftlog.analysis.experiment",
    "ftlog.features": "ftlog.analysis.features",
    "ftlog.folders": "ftlog.inputs.folders",
    "ftlog.gate": "ftlog.analysis.gate",
    "ftlog.geometry": "ftlog.core.geometry",
    "ftlog.info": "ftlog.inputs.describe",
    "ftlog.journal": "ftlog.store.journal",
    "ftlog.labels": "ftlog.analysis.labels",
    "ftlog.meta": "ftlog.inputs.meta",
    "ftlog.modelcheck": "ftlog.analysis.modelcheck",
    "ftlog.modelfile": "ftlog.analysis.modelfile",
    "ftlog.names": "ftlog.core.names",
    "ftlog.notebook": "ftlog.view.notebook",
    "ftlog.options": "ftlog.converters.options",
    "ftlog.plausible": "ftlog.core.plausible",
    "ftlog.pool": "ftlog.batch.pool",
    "ftlog.pose": "ftlog.core.pose",
    "ftlog.progress": "ftlog.core.progress",
    "ftlog.ranged": "ftlog.converters.bags.backends.ranged",
    "ftlog.recording": "ftlog.view.trial",
    "ftlog.recovery": "ftlog.store.recovery",
    "ftlog.remote": "ftlog.store.remote",
    "ftlog.repair": "ftlog.store.repair",
    "ftlog.sameness": "ftlog.core.sameness",
    "ftlog.scaling": "ftlog.analysis.scaling",
    "ftlog.schema": "ftlog.core.schema",
    "ftlog.segment": "ftlog.analysis.segment",
    "ftlog.segment_batch": "ftlog.batch.segmentation",
    "ftlog.synthetic": "ftlog.sim.synthetic",
    "ftlog.tare": "ftlog.core.tare",
    "ftlog.timebase": "ftlog.core.timebase",
    "ftlog.trialfile": "ftlog.store.trialfile",
    "ftlog.units": "ftlog.core.units",
    "ftlog.viewer": "ftlog.view.viewer",
    "ftlog.views": "ftlog.view.views",
    "ftlog.vocab": "ftlog.core.vocab",
}
# a module that became a package -> the module that holds what the old one defined
BECAME_PACKAGE: dict[str, str] = {
    "ftlog.batch": "ftlog.batch.conversion",
    "ftlog.converters.csv": "ftlog.converters.csv.reader",
    "ftlog.export": "ftlog.export.writers",
    "ftlog.inputs": "ftlog.inputs.read",
}


def _said(old: str, new: str) -> None:
    said = f"{old} is now {new}: the old name goes in the next release"
    warnings.warn(said, DeprecationWarning, stacklevel=3)


class MovedFinder:  # a meta path finder and its loader (importlib.abc alone costs 10 ms to import)
    """Find an old module path and load it as the module at its new place (the same object)."""

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None,  # noqa: ARG002 - the finder protocol's
        target: ModuleType | None = None,  # noqa: ARG002
    ) -> ModuleSpec | None:
        """Return a spec for an old path (None for every other name)."""
        return ModuleSpec(fullname, cast("Loader", self)) if fullname in MOVED else None

    def create_module(self, spec: ModuleSpec) -> ModuleType:
        """Return the module at the new place, imported if it was not."""
        _said(spec.name, MOVED[spec.name])
        return import_module(MOVED[spec.name])

    def exec_module(self, module: ModuleType) -> None:
        """Run nothing: the new module ran when it was imported."""


def install() -> None:
    """Put the finder of old paths on `sys.meta_path` (once)."""
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedFinder())


def old_names(package: str) -> Callable[[str], object]:
    """Return a package's `__getattr__` that answers the names its old module defined, deprecated."""
    where = BECAME_PACKAGE[package]

    def getattr_(name: str) -> object:
        from importlib.util import find_spec  # noqa: PLC0415 - only when an old name is asked for

        if not name.startswith("_") and find_spec(f"{package}.{name}") is None:  # a submodule imports as one
            module = import_module(where)
            if name in getattr(module, "__all__", ()):
                _said(f"{package}.{name}", f"{where}.{name}")
                value = getattr(module, name)
                setattr(sys.modules[package], name, value)  # said once
                return value
        msg = f"module {package!r} has no attribute {name!r}"
        raise AttributeError(msg)

    return getattr_
