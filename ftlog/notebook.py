"""ftlog in a notebook: `show` puts trials in Rerun's embedded viewer, offline, the layout before the data."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ftlog.errors import OptionsError
from ftlog.schema import Trial

MOST_SHOWN = 8  # trial layouts shown one widget each; past that, the overview says more


def _trials(what: Any) -> list[Trial]:  # noqa: ANN401 - a trial, trials, a dataset or a path
    """Return the trials of whatever `show` was given."""
    if isinstance(what, Trial):
        return [what]
    if isinstance(what, str | Path):
        from ftlog.api import load  # noqa: PLC0415

        return load(what)
    if isinstance(what, Iterable):
        trials = list(what)
        if all(isinstance(t, Trial) for t in trials):
            return trials
    raise OptionsError(f"show takes a Trial, trials, a Dataset or a path, not {type(what).__name__}")


def show(
    what: Any,  # noqa: ANN401 - a trial, trials, a dataset or a path
    blueprint: str = "trial",
    *,
    width: int | None = None,
    height: int = 640,
) -> list[Any]:
    """Show trials in the notebook: one viewer per trial (`blueprint="trial"`) or one comparing them all.

    `what` is a Trial, a list of trials, a Dataset, or a path ftlog reads (a dataset folder, a
    bag, a CSV, …). The viewer's own files are inlined into the notebook (it works offline; set
    RERUN_NOTEBOOK_ASSET to a URL to load them from elsewhere), and each viewer gets its layout
    before its data. Returns the recordings shown (rerun RecordingStream objects). Needs the
    `notebook` extra: pip install "ftlog[notebook]".
    """
    os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "inline")  # read when rerun_notebook is first imported
    try:
        import rerun_notebook  # noqa: F401, PLC0415 - only to say what is missing, in one line
    except ImportError:
        raise OptionsError('ftlog.show needs the notebook extra: pip install "ftlog[notebook]"') from None
    import rerun as rr  # noqa: PLC0415

    from ftlog.blueprints import get  # noqa: PLC0415
    from ftlog.entities import APPLICATION, OVERVIEW_APPLICATION  # noqa: PLC0415
    from ftlog.recording import log_trial  # noqa: PLC0415

    trials = _trials(what)
    if not trials:
        raise OptionsError("show: no trials to show")
    if blueprint == "overview":
        from ftlog.compare import log_overview  # noqa: PLC0415

        rec = rr.RecordingStream(OVERVIEW_APPLICATION, recording_id="overview")
        rec.notebook_show(blueprint=get("overview", trials), width=width, height=height)  # layout first
        log_overview(trials, rec)
        rec.flush()
        return [rec]
    if blueprint != "trial":
        raise OptionsError(f"show: blueprint {blueprint!r}; choose trial or overview")
    if len(trials) > MOST_SHOWN:
        raise OptionsError(
            f"show: {len(trials)} trials would make {len(trials)} viewers; pass a few, or "
            'blueprint="overview" to compare them in one'
        )
    shown = []
    for trial in trials:
        rec = rr.RecordingStream(APPLICATION, recording_id=trial.meta.id)
        rec.notebook_show(blueprint=get("trial", [trial]), width=width, height=height)  # layout first
        log_trial(trial, rec, blueprint=None)
        rec.flush()
        shown.append(rec)
    return shown


__all__ = ["MOST_SHOWN", "show"]
