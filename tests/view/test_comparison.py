"""The compare view: chosen trials overlaid at their contact onsets, two trials' difference read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

from ftlog.core.schema import WRENCH
from ftlog.sim.synthetic import make_trial
from ftlog.view.comparison import difference
from ftlog.view.views import VIEWS


def _onset(trial, at: float):
    return trial.with_meta(trial.meta.replaced(phase_boundaries={"contact": at}))


def test_the_difference_is_taken_at_equal_times_from_onset_where_both_have_samples() -> None:
    first = _onset(make_trial(seed=1, duration=4.0, contact_time=1.0, noise=False), 1.0)
    second = _onset(
        make_trial(seed=1, duration=6.0, contact_time=2.5, noise=False), 2.5
    )  # the same push, later
    grid, values = difference(first, second)
    assert grid[0] == -1_000_000_000  # the first trial starts 1 s before its onset, the second 2.5 s
    assert grid[-1] <= 3_000_000_000  # and ends 3 s after it: no value past either trial's end
    np.testing.assert_allclose(values, 0.0, atol=1e-9)  # one push, aligned: no difference
    stronger = first.with_columns(Fz=np.asarray(first["Fz"]) * 2.0)
    _, values = difference(first, stronger)
    np.testing.assert_allclose(
        values[:, WRENCH.index("Fz")], np.interp(grid, _ns(first), first["Fz"]), atol=1e-9
    )


def _ns(trial) -> np.ndarray:
    return np.round((np.asarray(trial["t"]) - trial.meta.phase_boundaries["contact"]) * 1e9).astype(np.int64)


def test_the_compare_view_writes_each_trial_per_channel_and_two_trials_difference(tmp_path: Path) -> None:
    trials = [_onset(make_trial(offset=(x, 0.0, 0.0), seed=k, duration=3.0), 2.0)
              for k, x in enumerate((0.003, -0.003))]  # fmt: skip
    path = VIEWS["compare"].save_all(trials, tmp_path / "compare.rrd")
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    assert (recording.application_id, recording.recording_id) == ("ftlog compare", "compare")
    frame = reader.stream(store=recording).collect().reader(index="time").to_pandas()
    for trial in trials:
        for channel in WRENCH:
            column = f"/compare/{channel}/{trial.meta.id}:Scalars:scalars"
            got = np.concatenate(frame[column].dropna().to_numpy())
            np.testing.assert_array_equal(got, np.asarray(trial[channel]))
    grid, values = difference(*trials)
    got = np.concatenate(frame["/compare/difference/Mx:Scalars:scalars"].dropna().to_numpy())
    np.testing.assert_allclose(got, values[:, WRENCH.index("Mx")])
    assert len(grid) == len(got)
