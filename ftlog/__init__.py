"""ftlog: force/torque recordings of robot contact tasks in one schema, for analysis and Rerun.

Names are imported when first used (PEP 562), so `import ftlog` and the command line start at once.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

from ftlog import moved

moved.install()

if TYPE_CHECKING:
    from ftlog.api import load, save
    from ftlog.batch.conversion import ConvertReport, convert
    from ftlog.core.schema import Counts, Offset, Source, Trial, TrialMeta
    from ftlog.errors import (
        DatasetError,
        DuplicateInputWarning,
        FormatError,
        FtlogError,
        FtlogWarning,
        OptionsError,
        SchemaError,
        TrialWarning,
    )
    from ftlog.inputs.meta import MetaSpec
    from ftlog.inputs.read import read_trials
    from ftlog.store.dataset import Dataset
    from ftlog.view.notebook import show
    from ftlog.view.rrdfiles import save_rrd
    from ftlog.view.trial import log_trial

# Public name -> the module that defines it.
_WHERE = {
    "ConvertReport": "ftlog.batch.conversion",
    "convert": "ftlog.batch.conversion",
    "read_trials": "ftlog.inputs.read",
    "Dataset": "ftlog.store.dataset",
    "DatasetError": "ftlog.errors",
    "DuplicateInputWarning": "ftlog.errors",
    "FormatError": "ftlog.errors",
    "FtlogError": "ftlog.errors",
    "FtlogWarning": "ftlog.errors",
    "TrialWarning": "ftlog.errors",
    "OptionsError": "ftlog.errors",
    "SchemaError": "ftlog.errors",
    "MetaSpec": "ftlog.inputs.meta",
    "Counts": "ftlog.core.schema",
    "Offset": "ftlog.core.schema",
    "Source": "ftlog.core.schema",
    "Trial": "ftlog.core.schema",
    "TrialMeta": "ftlog.core.schema",
    "load": "ftlog.api",
    "save": "ftlog.api",
    "log_trial": "ftlog.view.trial",
    "save_rrd": "ftlog.view.rrdfiles",
    "show": "ftlog.view.notebook",
}


def __getattr__(name: str) -> Any:  # noqa: ANN401 - whatever the named module defines
    """Import a public name from its module the first time it is asked for."""
    where = _WHERE.get(name)
    if where is None:
        msg = f"module 'ftlog' has no attribute {name!r}"
        raise AttributeError(msg)
    value = getattr(import_module(where), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_WHERE])


__all__ = [
    "ConvertReport",
    "Counts",
    "Dataset",
    "DatasetError",
    "DuplicateInputWarning",
    "FormatError",
    "FtlogError",
    "FtlogWarning",
    "MetaSpec",
    "Offset",
    "OptionsError",
    "SchemaError",
    "Source",
    "Trial",
    "TrialMeta",
    "TrialWarning",
    "__version__",
    "convert",
    "load",
    "log_trial",
    "read_trials",
    "save",
    "save_rrd",
    "show",
]
