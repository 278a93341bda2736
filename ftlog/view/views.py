"""What ftlog shows: a registry of views, each a layout, the trials one recording holds, how they are logged.

A view is what `ftlog view --blueprint NAME` and `ftlog.show(..., blueprint=NAME)` make. Adding one
is an entry here and its layout in `ftlog.blueprints` (README, "Adding a view"). This module loads
no Rerun: the command line takes its choices from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING

from ftlog.errors import OptionsError
from ftlog.view.entities import APPLICATION, COMPARE_APPLICATION, OVERVIEW_APPLICATION, trial_application

if TYPE_CHECKING:
    import rerun as rr
    import rerun.blueprint as rrb

    from ftlog.core.schema import Trial


@dataclass(frozen=True)
class View:
    """One way of looking at trials.

    `whole`: one recording of all the trials (a comparison), else one recording per trial.
    `log` names the function that logs a recording's trials ("module:function", called with the
    trials and the recording stream); `offered`: a choice of `ftlog view` and `ftlog.show`. (A
    policy episode is no trial: `ftlog.view.episode` logs it, with the `policy` layout.)
    """

    name: str
    help: str
    whole: bool
    log: str
    application: str = APPLICATION
    offered: bool = True

    def application_of(self, trials: Sequence[Trial]) -> str:
        """Return the application of one recording of this view: a per-trial view's is its trial's own."""
        return self.application if self.whole else trial_application(trials[0].meta.id)

    def groups(self, trials: Sequence[Trial]) -> list[list[Trial]]:
        """Return the trials of each recording this view makes of `trials`."""
        return [list(trials)] if self.whole else [[t] for t in trials]

    def layout(self, trials: Sequence[Trial], *, listed: bool = False) -> rrb.Blueprint:
        """Return the layout fitted to one recording's trials (`listed`: one of several shown together)."""
        from ftlog.blueprints import get  # noqa: PLC0415 - rerun loads only here

        return get(self.name, trials, listed=listed)

    def log_into(self, trials: Sequence[Trial], rec: rr.RecordingStream) -> None:
        """Log one recording's trials into `rec`."""
        module, _, function = self.log.partition(":")
        getattr(import_module(module), function)(trials, rec)

    def save(self, trials: Sequence[Trial], path: Path, *, listed: bool = False) -> Path:
        """Write one recording's trials as an .rrd file, its layout in it, atomically."""
        from ftlog.view.rrdfiles import recording_file  # noqa: PLC0415

        name = self.name if self.whole else trials[0].meta.id
        layout = self.layout(trials, listed=listed)
        with recording_file(path, name, layout, self.application_of(trials)) as rec:
            self.log_into(trials, rec)
        return path

    def save_layouts(self, trials: Sequence[Trial], path: Path, applications: Sequence[str] = ()) -> Path:
        """Write this view's layouts alone as one Rerun blueprint file (.rbl), atomically.

        One layout for each recording the view makes of `trials` (under its application), or,
        for `applications` (those of .rrd files given), this view's layout under each; with
        neither, the layout under ftlog's own application.
        """
        import tempfile  # noqa: PLC0415

        from ftlog.view.rrdfiles import merge_rrds  # noqa: PLC0415

        pairs = [(self.application_of(g), self.layout(g)) for g in self.groups(trials)] if trials else []
        pairs += [(app, self.layout(trials)) for app in dict.fromkeys(applications)]
        pairs = pairs or [(self.application, self.layout(trials))]
        with tempfile.TemporaryDirectory(prefix="ftlog-layouts-", dir=path.parent) as scratch:
            parts = []
            for i, (app, layout) in enumerate(pairs):
                layout.save(app, Path(scratch) / f"{i:05d}.rbl")
                parts.append(Path(scratch) / f"{i:05d}.rbl")
            return merge_rrds(parts, path)

    def save_all(self, trials: Sequence[Trial], path: Path) -> Path:
        """Write every recording this view makes of `trials` into one .rrd file."""
        if self.whole:
            return self.save(trials, path)
        from ftlog.view.rrdfiles import save_rrds  # noqa: PLC0415

        return save_rrds(trials, path, blueprint=self.name)


VIEWS: dict[str, View] = {
    view.name: view
    for view in (
        View(
            "trial",
            "one recording a trial: F/T plots, the peg and hole in 3D, phases, labels, predictions",
            whole=False,
            log="ftlog.view.trial:log_one",
        ),
        View(
            "overview",
            "one recording comparing the trials: each shape's channels at their onsets, the offsets mapped",
            whole=True,
            log="ftlog.view.compare:log_overview",
            application=OVERVIEW_APPLICATION,
        ),
        View(
            "compare",
            "one recording of the trials given, each channel overlaid at contact onset; two's difference",
            whole=True,
            log="ftlog.view.comparison:log_comparison",
            application=COMPARE_APPLICATION,
        ),
        View(
            "sim",
            "one recording a trial, laid out as a replay in the simulator is (ftlog replay)",
            whole=False,
            log="ftlog.view.trial:log_one",
        ),
    )
}
OFFERED = tuple(name for name, view in VIEWS.items() if view.offered)


def view_of(name: str) -> View:
    """Return the view called `name` (an error naming the views offered)."""
    if name not in VIEWS or not VIEWS[name].offered:
        raise OptionsError(f"unknown view {name!r}; choose one of {', '.join(OFFERED)}")
    return VIEWS[name]


__all__ = ["OFFERED", "VIEWS", "View", "view_of"]
