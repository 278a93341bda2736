"""ftlog in a notebook: `show` puts trials in Rerun's embedded viewer, offline, the layout before the data."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ftlog.core.schema import Trial
from ftlog.errors import OptionsError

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


def check_versions(notebook: str) -> None:
    """Refuse a rerun-notebook of another release than rerun-sdk (its widget reads only its own)."""
    from importlib.metadata import version  # noqa: PLC0415

    sdk = version("rerun-sdk")
    if notebook.split(".")[:2] != sdk.split(".")[:2]:
        raise OptionsError(
            f"ftlog.show: rerun-notebook {notebook} cannot show the data of rerun-sdk {sdk} (the widget "
            f"reads only its own release; {notebook} is the newest rerun-notebook on the package index): "
            f'pip install "ftlog[notebook]" (rerun-sdk {notebook}) for notebooks, or use `ftlog view`'
        )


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
        import rerun_notebook  # noqa: PLC0415 - only to say what is missing, in one line
    except ImportError:
        raise OptionsError('ftlog.show needs the notebook extra: pip install "ftlog[notebook]"') from None
    check_versions(getattr(rerun_notebook, "__version__", "?"))
    from ftlog.view.views import view_of  # noqa: PLC0415

    view = view_of(blueprint)
    trials = _trials(what)
    if not trials:
        raise OptionsError("show: no trials to show")
    if not view.whole and len(trials) > MOST_SHOWN:
        raise OptionsError(
            f"show: {len(trials)} trials would make {len(trials)} viewers; pass a few, or "
            'blueprint="overview" to compare them in one'
        )
    import rerun as rr  # noqa: PLC0415
    from rerun.notebook import Viewer  # noqa: PLC0415

    shown = []
    for group in view.groups(trials):
        name = view.name if view.whole else group[0].meta.id
        rec = rr.RecordingStream(view.application_of(group), recording_id=name)
        rec.send_recording_name(name)
        viewer = Viewer(width=width, height=height, recording=rec, blueprint=view.layout(group))  # type: ignore[arg-type]
        viewer.display()  # the layout first, then the data once the viewer is up
        view.log_into(group, rec)
        rec.flush()
        shown.append(viewer)
    return shown


__all__ = ["MOST_SHOWN", "check_versions", "show"]
