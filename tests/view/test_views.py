"""Every layout as a user sees it: its blueprint read back, its lanes' data, its screenshot in Chromium.

What a user would check by eye, checked from the recording itself: every plot and lane opening
on the same time range, no legend over the overview's curves, every lane with a
bar of some width. The screenshots are kept in build/artifacts/ (the README's images come from
this test).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rerun.chunk import RrdReader

from ftlog.analysis.segment import apply, segment
from ftlog.sim.synthetic import make_trial
from ftlog.view.rrdfiles import save_rrd

from ..conftest import SAMPLES
from ..webviewer import ARTIFACTS, shoot, shoot_each

pytestmark = pytest.mark.slow  # five layouts in headless Chromium: ~2 min

LINKED = 2  # TimeAxis:link LinkToGlobal
SIM_TRIAL = "sim-n4-x+3.0-y+0.0-a+0-s0"


def blueprint_of(path: Path) -> dict[str, dict[str, Any]]:
    """Return each view of an .rrd's layout (kind, name, time axis, legend), read back from the file."""
    reader = RrdReader(path)
    views: dict[str, dict[str, Any]] = {}
    for store in reader.blueprints():
        for chunk in reader.stream(store=store).to_chunks():
            parts = str(chunk.entity_path).strip("/").split("/")
            if parts[0] != "view" or len(parts) < 2:
                continue
            batch = chunk.to_record_batch()
            view = views.setdefault(parts[1], {})
            for field in batch.schema:
                values = batch.column(field.name).to_pylist()
                if values and values[-1] is not None and ":" in field.name:
                    view[field.name] = values[-1][0] if isinstance(values[-1], list) else values[-1]
    return views


def _plots(views: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    kinds = ("TimeSeries", "StateTimeline")
    return [v for v in views.values() if v.get("ViewBlueprint:class_identifier") in kinds]


def check_axes_shared(views: dict[str, dict[str, Any]]) -> None:
    """Every plot and lane opens on one time range (the recording's), or all are linked."""
    plots = _plots(views)
    assert plots
    ranges = {str(v.get("TimeAxis:view_range")) for v in plots}
    links = {v.get("TimeAxis:link") for v in plots}
    assert len(ranges) == 1, ranges
    assert ranges != {"None"} or links == {LINKED}, (ranges, links)


def lanes_of(path: Path) -> dict[str, tuple[list[str], int, int]]:
    """Return each state lane's (states, first change ns, last ns of the recording) on `time`."""
    reader = RrdReader(path)
    store = reader.recordings()[0]
    frame = reader.stream(store=store).collect().reader(index="time").to_pandas()
    end = int(frame["time"].astype("int64").max())
    lanes = {}
    for column in frame.columns:
        if column.endswith(":StateChange:state"):
            rows = frame[column].notna()
            states = [str(v[0]) for v in frame[column][rows]]
            lanes[column.split(":")[0]] = (states, int(frame["time"][rows].astype("int64").min()), end)
    return lanes


def check_lanes_have_width(path: Path) -> dict[str, tuple[list[str], int, int]]:
    lanes = lanes_of(path)
    assert lanes
    for lane, (states, first, end) in lanes.items():
        assert states, lane
        assert first < end, f"{lane}: its first bar starts at the recording's end: no width"
    return lanes


@pytest.mark.layout
def test_trial_with_a_prediction(browser, tmp_path: Path) -> None:
    trial = make_trial(duration=10.0)
    trial = apply(trial, segment(trial))
    end = float(trial["t"][-1])
    made = {"start": 0.0, "time": end, "label": "move right", "confidence": 0.81, "model": "mlp (t1)"}
    trial = trial.with_meta(replace(trial.meta, predictions={"t1": [made]}))
    path = save_rrd(trial, tmp_path / "trial.rrd")
    check_axes_shared(blueprint_of(path))
    lanes = check_lanes_have_width(path)
    assert set(lanes) == {"/phase", "/predictions/t1"}
    state, shot = shoot(browser, path, trial.meta.id, ARTIFACTS / "layout-trial.png")
    assert "Recording:ftlog\\:synthetic-n4-s0:" in state  # its own application (Rerun escapes the ':')
    assert len(shot) > 50_000


@pytest.mark.layout
def test_overview_of_a_five_shape_grid(browser, cli, tmp_path: Path) -> None:
    grid = tmp_path / "grid"
    run = cli("simulate", "--grid", "--shapes", "3,4,5,6,200", "--step", "3", "--limit", "3", "-o", grid)
    assert run.code == 0, run.err
    path = tmp_path / "overview.rrd"
    assert cli("view", grid, "--blueprint", "overview", "--save", path).code == 0
    views = blueprint_of(path)
    check_axes_shared(views)
    series = [v for v in views.values() if v.get("ViewBlueprint:class_identifier") == "TimeSeries"]
    assert len(series) == 5 * 4  # four channels per shape
    assert all(v.get("PlotLegend:visible") is False for v in series)  # no legend over the curves
    maps = [v for v in views.values() if v.get("ViewBlueprint:class_identifier") == "2D"]
    assert sorted(v["ViewBlueprint:space_origin"] for v in maps) == sorted(
        f"offsets/n{n}" for n in (3, 4, 5, 6, 200)
    )  # one labelled map per shape
    state, shot = shoot(browser, path, "overview", ARTIFACTS / "layout-overview.png")
    assert "Recording:ftlog overview:" in state
    assert len(shot) > 50_000


@pytest.mark.layout
def test_a_real_bag(browser, cli, realdata: Path, tmp_path: Path) -> None:
    path = tmp_path / "real.rrd"
    assert cli("convert", realdata / "ros1" / "Test_metal_1.bag", "-o", path, "-q").code == 0
    views = blueprint_of(path)
    check_axes_shared(views)
    (space,) = [v for v in views.values() if v.get("ViewBlueprint:class_identifier") == "3D"]
    assert space["ViewBlueprint:display_name"].startswith("Tracked pose")  # not 'Peg and hole'
    state, shot = shoot(browser, path, "Test_metal_1", ARTIFACTS / "layout-real-bag.png")
    assert "Recording:ftlog\\:Test_metal_1:" in state
    assert len(shot) > 50_000


@pytest.mark.layout
def test_a_replay(browser, cli, tmp_path: Path) -> None:
    path = tmp_path / "replay.rrd"
    run = cli("replay", SAMPLES / "sim" / f"{SIM_TRIAL}.bag", "-o", path)
    assert run.code == 0, run.err
    check_axes_shared(blueprint_of(path))
    state, shot = shoot(browser, path, f"{SIM_TRIAL}-replay", ARTIFACTS / "layout-replay.png")
    assert "Recording:ftlog:" in state
    assert len(shot) > 50_000


@pytest.mark.layout
def test_a_policy_episode(browser, cli, tmp_path: Path) -> None:
    run = cli("policy", "--shape", "4", "--episodes", "1", "--max-actions", "4", "--rrd", tmp_path)
    assert run.code == 0, run.err
    (path,) = tmp_path.glob("policy-*.rrd")
    check_axes_shared(blueprint_of(path))
    lanes = check_lanes_have_width(path)
    assert "/policy/outcome" in lanes
    for lane in [lane for lane in lanes if lane != "/policy/outcome"]:
        states = lanes[lane][0]  # numbered answers: one bar per push, two equal ones never merged
        assert [s.split(":")[0] for s in states] == [str(k + 1) for k in range(len(states))], states
    state, shot = shoot(browser, path, path.stem, ARTIFACTS / "layout-policy.png")
    assert "Recording:ftlog:" in state
    assert len(shot) > 50_000


FZ = (80, 140, 240)  # the Fz curve's colour (ftlog.view.entities.FORCE_COLORS)


def _force_curve(png: bytes) -> tuple[float, float]:
    """Return how much of the force plot's width and height the Fz curve spans, in a 1400x900 shot."""
    import io

    import numpy as np
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    blue = np.all(np.abs(pixels - np.array(FZ)) < 30, axis=-1)[60:450, 300:915]  # right of the legend
    rows = np.flatnonzero(blue.any(axis=1))
    down = float((rows.max() - rows.min()) / blue.shape[0]) if len(rows) else 0.0
    return float(blue.any(axis=0).mean()), down


def test_each_trial_of_a_file_is_shown_on_its_own_range_after_switching_to_it(
    browser, tmp_path: Path
) -> None:
    """Every trial of one .rrd took the last one's layout: a 4 s trial on a 10 s axis, curves cut.

    Switched to as a user does (a click in the recordings' list), each trial fills its plot:
    its whole duration across, its own force range down.
    """
    import numpy as np

    from ftlog.view.rrdfiles import save_rrds

    long = make_trial(seed=2, duration=10.0, trial_id="long")
    trials = [make_trial(seed=1, duration=4.0, trial_id="short"),
              long.with_columns(Fz=np.asarray(long["Fz"]) * 0.3),  # a 9 N push: another force range
              make_trial(seed=3, duration=6.0, trial_id="mid")]  # fmt: skip
    path = save_rrds(trials, tmp_path / "three.rrd")
    shots = shoot_each(browser, path, {t.meta.id for t in trials}, "switched")
    for trial_id, png in shots.items():
        across, down = _force_curve(png)
        assert across > 0.9, (trial_id, across)  # the whole trial, not a stretch of another's axis
        assert down > 0.5, (trial_id, down)  # its own range: neither flattened nor cut


@pytest.mark.layout
def test_two_trials_compared(browser, cli, tmp_path: Path) -> None:
    paper = sorted((SAMPLES / "paper").glob("peg4_*.csv"))[:2]
    segmented = tmp_path / "ds"
    assert cli("segment", *paper, "--dataset", segmented).code == 0
    path = tmp_path / "compare.rrd"
    run = cli("view", segmented, "--blueprint", "compare", "--save", path)
    assert run.code == 0, run.err
    views = blueprint_of(path)
    check_axes_shared(views)
    series = [v for v in views.values() if v.get("ViewBlueprint:class_identifier") == "TimeSeries"]
    assert len(series) == 6 + 2  # a plot a channel, and the two trials' difference of force and torque
    state, shot = shoot(browser, path, "compare", ARTIFACTS / "layout-compare.png")
    assert "Recording:ftlog compare:" in state
    assert len(shot) > 50_000


TRANSIENT = (243, 188, 86)  # the transient bar as the lane draws PHASE_COLORS' (240, 170, 40)


def _columns_of(png: bytes, colour: tuple[int, int, int], rows: slice) -> np.ndarray:
    """Return the pixel columns of the left half of a 1400x900 shot where `colour` shows in `rows`."""
    import io

    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)[rows, :830]
    return np.flatnonzero(np.all(np.abs(pixels - np.array(colour)) < 30, axis=-1).any(axis=0))


def _lowest_column(png: bytes, colour: tuple[int, int, int], rows: slice = slice(80, 360)) -> int:
    """Return the column of the lowest pixel of `colour` in some rows of a 1400x900 shot's left side."""
    import io

    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)[rows, 40:830]
    found = np.all(np.abs(pixels - np.array(colour)) < 30, axis=-1)
    rows, columns = np.nonzero(found)
    return int(columns[np.argmax(rows)]) + 40 if len(rows) else -1


def test_a_zoom_on_the_force_plot_zooms_the_torque_plot_and_the_lanes(browser, tmp_path: Path) -> None:
    """'Zoom one, all follow': a Ctrl+wheel over the force plot widens the push in every panel.

    Measured on the pixels: the Fz drop (force plot), the torque curves' span and the transient
    bar of the phase lane, before and after the zoom.
    """
    import time

    from ..webviewer import open_viewer, served, shot_when_drawn

    trial = make_trial(duration=10.0)
    trial = apply(trial, segment(trial))
    path = save_rrd(trial, tmp_path / "zoom.rrd")
    errors: list[str] = []
    with served(path) as port:
        page = open_viewer(browser, port, trial.meta.id, errors)
        time.sleep(3.0)
        before = shot_when_drawn(page, ARTIFACTS / "zoom-before.png")
        page.mouse.move(100, 250)  # over the force plot, at +1 s, left of the push
        page.keyboard.down("Control")
        for _ in range(2):
            page.mouse.wheel(0, -120)
            time.sleep(0.2)
        page.keyboard.up("Control")
        time.sleep(3.0)
        after = shot_when_drawn(page, ARTIFACTS / "zoom-after.png")
        page.close()
    assert not errors, errors
    lane = slice(790, 820)  # the /phase bar's row
    bar_before, bar_after = _columns_of(before, TRANSIENT, lane), _columns_of(after, TRANSIENT, lane)
    assert len(bar_before), "no transient bar before the zoom"
    assert len(bar_after) > 1.5 * len(bar_before), (len(bar_before), len(bar_after))  # the lane followed
    spike_before, spike_after = _lowest_column(before, FZ), _lowest_column(after, FZ)
    assert spike_after > spike_before + 50, (spike_before, spike_after)  # the force plot zoomed
    mx = (250, 160, 120)  # Mx's colour (TORQUE_COLORS): its dip at +0.8 s, the torque plot's lowest point
    dip_before = _lowest_column(before, mx, slice(420, 712))
    dip_after = _lowest_column(after, mx, slice(420, 712))
    assert dip_before > 0
    assert dip_after != dip_before, dip_before  # the torque plot moved with the zoom


def test_the_demo_file_opens_on_its_overview(browser, cli, tmp_path: Path) -> None:
    """`make demo` joins the trials, then the overview: the viewer opens on the last recording."""
    import time

    from ftlog.view.rrdfiles import merge_rrds

    from ..webviewer import active_recording, open_viewer, served

    paper = sorted((SAMPLES / "paper").glob("peg4_*.csv"))[:2]
    segmented = tmp_path / "ds"
    assert cli("segment", *paper, "--dataset", segmented).code == 0
    assert cli("view", segmented, "--blueprint", "overview", "--save", tmp_path / "overview.rrd").code == 0
    assert cli("view", segmented, "--save", tmp_path / "trials.rrd").code == 0
    demo = merge_rrds([tmp_path / "trials.rrd", tmp_path / "overview.rrd"], tmp_path / "demo.rrd")
    errors: list[str] = []
    with served(demo) as port:
        page = open_viewer(browser, port, "overview", errors)
        time.sleep(5.0)  # every recording in
        shown = active_recording(page)
        page.screenshot(path=str(ARTIFACTS / "demo-first-screen.png"))
        page.close()
    assert not errors, errors
    assert shown == "overview", shown
