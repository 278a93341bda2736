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
    width: int | str = "auto",
    height: int = 640,
) -> list[Any]:
    """Show trials in the notebook: one viewer per trial (`blueprint="trial"`) or one comparing them all.

    `what` is a Trial, a list of trials, a Dataset, or a path ftlog reads (a dataset folder, a
    bag, a CSV, …). The viewer's own files are inlined into the notebook (it works offline; set
    RERUN_NOTEBOOK_ASSET to a URL to load them from elsewhere), each viewer is as wide as the
    cell ("auto") and gets its layout before its data. Returns the viewers shown
    (`rerun.notebook.Viewer`). Needs the `notebook` extra: pip install "ftlog[notebook]".
    """
    os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "inline")  # read when rerun_notebook is first imported
    try:
        import rerun_notebook  # noqa: F401, PLC0415 - only to say what is missing, in one line
    except ImportError:
        raise OptionsError('ftlog.show needs the notebook extra: pip install "ftlog[notebook]"') from None
    if blueprint not in ("trial", "overview"):
        raise OptionsError(f"show: blueprint {blueprint!r}; choose trial or overview")
    trials = _trials(what)
    if not trials:
        raise OptionsError("show: no trials to show")
    if blueprint == "trial" and len(trials) > MOST_SHOWN:
        raise OptionsError(
            f"show: {len(trials)} trials would make {len(trials)} viewers; pass a few, or "
            'blueprint="overview" to compare them in one'
        )
    import rerun as rr  # noqa: PLC0415
    from rerun.notebook import Viewer  # noqa: PLC0415

    from ftlog.blueprints import get  # noqa: PLC0415
    from ftlog.compare import log_overview  # noqa: PLC0415
    from ftlog.entities import APPLICATION, OVERVIEW_APPLICATION  # noqa: PLC0415
    from ftlog.recording import log_trial  # noqa: PLC0415

    shown = []
    groups = [trials] if blueprint == "overview" else [[t] for t in trials]
    for group in groups:
        if blueprint == "overview":
            rec = rr.RecordingStream(OVERVIEW_APPLICATION, recording_id="overview")
        else:
            rec = rr.RecordingStream(APPLICATION, recording_id=group[0].meta.id)
        viewer = Viewer(width=width, height=height, recording=rec, blueprint=get(blueprint, group))  # type: ignore[arg-type]
        viewer.display()  # the layout first, then the data once the viewer is up
        if blueprint == "overview":
            log_overview(group, rec)
        else:
            log_trial(group[0], rec, blueprint=None)
        rec.flush()
        shown.append(viewer)
    return shown


__all__ = ["MOST_SHOWN", "show"]
