"""Trials logged to Rerun column-wise: F/T series, the peg and hole in 3D, phases, labels, metadata."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import rerun as rr

from ftlog.core.geometry import SceneParams, peg_outline, wall_boxes
from ftlog.core.schema import PHASE, PHASES, POSE, STAMP, TIME, Offset, Trial
from ftlog.core.vocab import MIN_CONFIDENCE
from ftlog.view.entities import (
    ARROW_SCALE,
    CONFIDENCE,
    FORCE,
    FORCE_COLORS,
    HOLE,
    LABELS,
    META,
    PATH,
    PEG,
    PEG_HEIGHT,
    PEG_SHAPE,
    PHASE_COLORS,
    PHASE_LANE,
    PREDICTIONS,
    TORQUE,
    TORQUE_COLORS,
    WORLD,
    WRENCH_ARROW,
    trial_application,
)


def time_columns(trial: Trial, rows: np.ndarray[Any, Any] | None = None) -> list[rr.TimeColumn]:
    """Return the timelines of some rows (all when None).

    `time` from the start, `sample`, and `stamp` when absolute time is known; times go in as
    int64 ns (float seconds would round).
    """

    def pick(name: str) -> np.ndarray[Any, Any]:
        values = np.asarray(trial[name])
        return values if rows is None else values[rows]

    ns = np.round(pick(TIME) * 1e9).astype(np.int64)
    columns = [
        rr.TimeColumn("time", duration=ns.astype("timedelta64[ns]")),
        rr.TimeColumn("sample", sequence=pick("cont")),
    ]
    if STAMP in trial:
        columns.append(rr.TimeColumn("stamp", timestamp=pick(STAMP).astype("datetime64[ns]")))
    return columns


def _scene(trial: Trial) -> SceneParams:
    """Return the geometry to draw: the trial's shape and clearance, else a square peg."""
    params: dict[str, Any] = {}
    scene = trial.meta.user.get("scene")
    if isinstance(scene, dict):
        params.update({k: v for k, v in scene.items() if k in SceneParams.__dataclass_fields__})
    if trial.meta.shape_sides is not None:
        params["shape_sides"] = trial.meta.shape_sides
    if trial.meta.clearance is not None:
        params["clearance"] = trial.meta.clearance
    return SceneParams(**params)


def _prism(outline: Sequence[tuple[float, float]], height: float) -> rr.Mesh3D:
    """Return a closed prism over an outline, bottom face at z = 0."""
    n = len(outline)
    vertices = [(x, y, 0.0) for x, y in outline] + [(x, y, height) for x, y in outline]
    triangles = [(0, k + 1, k) for k in range(1, n - 1)] + [(n, n + k, n + k + 1) for k in range(1, n - 1)]
    for k in range(n):
        j = (k + 1) % n
        triangles += [(k, j, n + j), (k, n + j, n + k)]
    return rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles, albedo_factor=(220, 90, 50, 200))


def log_geometry(rec: rr.RecordingStream, trial: Trial) -> None:
    """Log the peg and the hole where the shape is known (the pose is then hole-relative), else axes."""
    if trial.meta.shape_sides is None:  # a tracked pose, no known peg: its axes, and no hole to guess at
        axes = np.eye(3) * 0.02
        colors = [(230, 80, 80), (90, 200, 90), (80, 140, 240)]  # x, y, z: red, green, blue
        rec.log(PEG_SHAPE, rr.Arrows3D(vectors=axes, colors=colors, radii=0.0008), static=True)
        return
    scene = _scene(trial)
    boxes = wall_boxes(scene)
    rec.log(
        HOLE,
        rr.Boxes3D(
            centers=[b.center for b in boxes],
            half_sizes=[b.half_size for b in boxes],
            quaternions=[rr.Quaternion(xyzw=(b.quat[1], b.quat[2], b.quat[3], b.quat[0])) for b in boxes],
            colors=(150, 160, 170, 255),
            fill_mode="solid",
        ),
        static=True,
    )
    rec.log(PEG_SHAPE, _prism(peg_outline(scene), PEG_HEIGHT), static=True)


def _log_pose(rec: rr.RecordingStream, trial: Trial, path: _Path) -> None:
    """Log the peg's pose and the force arrow of some rows; their points go into `path`."""
    known = np.ones(len(trial), dtype=bool)
    for name in POSE:  # channel by channel: no N x 4 copy
        known &= np.isfinite(trial[name])
    if not known.any():
        return
    rows = None if known.all() else np.flatnonzero(known)  # None: every row, no fancy indexing

    def pick(name: str) -> np.ndarray[Any, Any]:
        values = np.asarray(trial[name])
        return values if rows is None else values[rows]

    index = time_columns(trial, rows)
    n = len(trial) if rows is None else len(rows)
    half = pick("Az") / 2
    quats = np.zeros((n, 4))
    quats[:, 2], quats[:, 3] = np.sin(half), np.cos(half)
    translation = np.empty((n, 3))
    for k, name in enumerate(("Px", "Py", "Pz")):
        translation[:, k] = pick(name)
    rec.send_columns(
        PEG, indexes=index, columns=rr.Transform3D.columns(translation=translation, quaternion=quats)
    )
    if not path.seen:  # the first rows with a pose
        rec.log(
            WRENCH_ARROW,
            rr.Arrows3D.from_fields(
                origins=[(0.0, 0.0, PEG_HEIGHT)], colors=(250, 220, 60, 255), radii=0.0015
            ),
            static=True,
        )
    path.add(translation)
    # The force on the peg (the opposite of the sensor's reading), drawn from the peg's top.
    vectors = np.empty((n, 3))
    for k, name in enumerate(("Fx", "Fy", "Fz")):
        vectors[:, k] = pick(name) * -ARROW_SCALE
    rec.send_columns(WRENCH_ARROW, indexes=index, columns=rr.Arrows3D.columns(vectors=vectors))


class _Path:
    """The path of the peg as its rows are sent, thinned to at most 2 x MOST points (every k-th kept)."""

    MOST = 500_000

    def __init__(self) -> None:
        self.kept: list[np.ndarray[Any, Any]] = []
        self.step, self.seen = 1, 0

    def add(self, points: np.ndarray[Any, Any]) -> None:
        """Take in some consecutive points of the path."""
        start = (-self.seen) % self.step  # every step-th point of the whole path, wherever a batch begins
        self.kept.append(points[start :: self.step].copy())
        self.seen += len(points)
        if sum(len(k) for k in self.kept) > 2 * self.MOST:
            joined = np.concatenate(self.kept)
            self.kept, self.step = [joined[::2]], self.step * 2

    def log(self, rec: rr.RecordingStream) -> None:
        """Log the path as one static line (nothing when no pose was sent)."""
        if not self.seen:
            return
        points = np.concatenate(self.kept)
        span = float(np.ptp(points, axis=0).max())
        radius = max(0.0004, span / 400)  # a path of 30 cm drawn as thick as one of 3 mm reads
        rec.log(PATH, rr.LineStrips3D([points], colors=(240, 200, 80, 255), radii=radius), static=True)


# Rows per send_columns call, and between two waits for Rerun's writer: its one encoding thread holds
# several copies of what it is given, so a 500 k-row call took 633 MB to write 4 M samples where 25 k-row
# calls took 195 MB; with no wait its queue grows with the recording (577 MB at 16 M), with one every
# 500 k rows it stays at ~210 MB, and is faster (benchmarks/bench_rrd.py measures it). A trial in
# parts waits before sending each part after the first: the writer works while the next is read.
SEND_ROWS = 25_000
WAIT_ROWS = 500_000


class Sender:
    """Sends a trial's rows to a recording in batches, whole or part by part; `finish` sends the rest."""

    def __init__(self, rec: rr.RecordingStream, *, wait: bool) -> None:
        self.rec, self.wait = rec, wait
        self.path = _Path()
        self.rows = 0

    def send(self, trial: Trial) -> None:
        """Send the F/T, the pose and the phases of some consecutive rows (a whole trial, or a part)."""
        rec = self.rec
        if not self.rows:
            rec.log(FORCE, rr.SeriesLines(names=["Fx", "Fy", "Fz"], colors=FORCE_COLORS, widths=1.5),
                    static=True)  # fmt: skip
            rec.log(TORQUE, rr.SeriesLines(names=["Mx", "My", "Mz"], colors=TORQUE_COLORS, widths=1.5),
                    static=True)  # fmt: skip
        if trial.has_pose and not self.path.seen:
            rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            log_geometry(rec, trial)
        _log_phases(rec, trial, first=not self.rows)
        if self.wait and self.rows:  # the part before is written, while this one was being read
            rec.flush()
        for start in range(0, len(trial), SEND_ROWS):
            batch = trial.rows(start, start + SEND_ROWS)
            times = time_columns(batch)
            wrench = batch.wrench
            rec.send_columns(FORCE, indexes=times, columns=rr.Scalars.columns(scalars=wrench[:, :3]))
            rec.send_columns(TORQUE, indexes=times, columns=rr.Scalars.columns(scalars=wrench[:, 3:]))
            _log_pose(rec, batch, self.path)
            self.rows += len(batch)
            sent = start + SEND_ROWS
            if self.wait and sent % WAIT_ROWS == 0 and len(trial) - sent > WAIT_ROWS // 2:
                rec.flush()  # within a long trial sent whole (parts wait between them)

    def finish(self, whole: Trial, samples: int | None = None) -> None:
        """Send what needs the whole trial (its summary, for one in parts): path, labels, facts."""
        self.path.log(self.rec)
        _log_labels(self.rec, whole)
        text = rr.TextDocument(_markdown(whole, samples), media_type=rr.MediaType.MARKDOWN)
        self.rec.log(META, text, static=True)


def _segmentation_confidence(trial: Trial) -> float | None:
    """Return the confidence of the segmentation that made the trial's phases, when it says."""
    report = trial.meta.user.get("segmentation")
    value = report.get("confidence") if isinstance(report, dict) else None
    return float(value) if isinstance(value, int | float) else None


def _pale(color: Any) -> tuple[int, int, int, int]:  # noqa: ANN401 - an RGB(A) tuple
    """Return a colour mixed two thirds with white."""
    r, g, b = (int(c) for c in tuple(color)[:3])
    return (255 - (255 - r) // 3, 255 - (255 - g) // 3, 255 - (255 - b) // 3, 255)


def _prediction_text(label: str, confidence: float, number: int | None) -> str:
    """Return a prediction's lane text: '2: move +x (0.81)', and 'low confidence' below MIN_CONFIDENCE."""
    text = f"{label} ({confidence:.2f})" if np.isfinite(confidence) else label
    if np.isfinite(confidence) and confidence < MIN_CONFIDENCE:
        text += ", low confidence"
    return text if number is None else f"{number + 1}: {text}"


def _log_phases(rec: rr.RecordingStream, trial: Trial, *, first: bool = True) -> None:
    """Log the phase lane at each change (the lane's states too, for a trial's first part)."""
    if PHASE in trial:
        phase = np.asarray(trial[PHASE])
        changes = np.flatnonzero(np.r_[True, phase[1:] != phase[:-1]])
        labels: list[str] = list(PHASES.values())
        colors: list[tuple[int, ...]] = list(PHASE_COLORS)
        sure = _segmentation_confidence(trial)
        if sure is not None and sure < MIN_CONFIDENCE:  # a guess: pale, and it says so
            labels = [f"{name}? (confidence {sure:.2f})" for name in labels]
            colors = [_pale(c) for c in colors]
        if first:
            rec.log(
                PHASE_LANE,
                rr.StateConfiguration(values=[str(k) for k in PHASES], labels=labels, colors=colors),
                static=True,
            )
        rec.send_columns(
            PHASE_LANE,
            indexes=time_columns(trial, changes),
            columns=rr.StateChange.columns(state=[str(int(phase[i])) for i in changes]),
        )


def _log_labels(rec: rr.RecordingStream, trial: Trial) -> None:
    """Log the labels (at the start) and the predictions (each where its window starts)."""
    first = np.array([0])
    for name, value in sorted(trial.meta.labels.items()):
        rec.send_columns(
            f"{LABELS}/{name}",
            indexes=time_columns(trial, first),
            columns=rr.StateChange.columns(state=[str(value)]),
        )
    for task, predictions in sorted(trial.meta.predictions.items()):
        if not predictions:
            continue
        # Each prediction's bar starts where the window it was made from starts (at its time, the
        # window's end, for predictions that do not say), so one made at the trial's last sample
        # still shows; it says its label, its confidence, and which one it is when there are several.
        when = np.array([float(p.get("start", p.get("time", trial[TIME][0]))) for p in predictions])
        rows = np.minimum(np.searchsorted(np.asarray(trial[TIME]), when), len(trial) - 1)
        index = time_columns(trial, rows)
        confidence = np.array([float(p.get("confidence", np.nan)) for p in predictions])
        states = [
            _prediction_text(str(p["label"]), c, k if len(predictions) > 1 else None)
            for k, (p, c) in enumerate(zip(predictions, confidence, strict=True))
        ]
        rec.send_columns(f"{PREDICTIONS}/{task}", indexes=index, columns=rr.StateChange.columns(state=states))
        # The confidence holds until the next prediction (or the trial's end): a staircase.
        ends = np.maximum(np.r_[rows[1:] - 1, len(trial) - 1], rows)
        steps = np.column_stack([rows, ends]).ravel()
        rec.log(f"{CONFIDENCE}/{task}", rr.SeriesLines(names=[task], widths=2.0), static=True)
        scalars = rr.Scalars.columns(scalars=np.repeat(confidence, 2))
        rec.send_columns(f"{CONFIDENCE}/{task}", indexes=time_columns(trial, steps), columns=scalars)


def _offset_text(offset: Offset | None) -> str:
    if offset is None:
        return "unknown"
    return f"x {offset.x * 1e3:.2f} mm, y {offset.y * 1e3:.2f} mm, angle {math.degrees(offset.angle):.1f}°"


def _markdown(trial: Trial, samples: int | None = None) -> str:
    """Return the trial's facts as Markdown (`samples`: of the whole, when `trial` is a summary)."""
    meta = trial.meta
    lines = [f"# {meta.id}", ""]
    facts = {
        "samples": len(trial) if samples is None else samples,
        "duration": f"{trial.duration:.3f} s",
        "sample rate": f"{meta.sample_rate:g} Hz" if meta.sample_rate else "unknown",
        "shape": f"{meta.shape_sides}-gon" if meta.shape_sides else "unknown",
        "offset": _offset_text(meta.offset),
        "clearance": f"{meta.clearance * 1e3:.2f} mm" if meta.clearance is not None else "unknown",
        "sensor frame": meta.sensor_frame or "unknown",
        "source": f"{meta.source.file or '-'} ({meta.source.format})",
    }
    report = meta.user.get("segmentation")
    if isinstance(report, dict):
        confidence = _segmentation_confidence(trial)
        shown = "unknown" if confidence is None else f"{confidence:.2f}"
        low = confidence is not None and confidence < MIN_CONFIDENCE
        facts["phases"] = (f"{report.get('method', '?')}, {report.get('status', '?')}, confidence {shown}"
                           + (" (low: the phase boundaries are a guess)" if low else ""))  # fmt: skip
    lines += [f"- **{k}**: {v}" for k, v in facts.items()]
    if meta.labels:
        lines += ["", "## Labels", *[f"- **{k}**: {v}" for k, v in meta.labels.items()]]
    if meta.predictions:
        lines += ["", "## Predictions"]
        for task, made in meta.predictions.items():
            last = made[-1] if made else {}
            confidence = float(last.get("confidence", float("nan")))
            model = last.get("model", "model")
            label = last.get("label", "-")
            lines.append(f"- **{task}**: {label} ({confidence:.2f}, {model}; {len(made)} made)")
    counts = meta.counts
    lines += ["", "## Counts", f"- read: {counts.read}"]
    lines += [f"- written: {counts.written}, merged: {counts.merged}", f"- dropped: {counts.dropped or 0}"]
    if meta.source.notes:
        lines += ["", "## Notes", *[f"- {note}" for note in meta.source.notes]]
    if meta.user:
        lines += ["", "## User fields", "```json", json.dumps(meta.user, indent=1, default=str), "```"]
    return "\n".join(lines)


def log_trial(
    trial: Trial,
    recording: rr.RecordingStream | None = None,
    *,
    blueprint: str | None = "trial",
    wait: bool = False,
) -> rr.RecordingStream:
    """Log one trial into `recording`, else the active one (as `rr.log` does), else a new one; return it.

    The layout `blueprint` (from ftlog.blueprints) is sent first, unless None. `wait`: wait for
    the recording's sink every WAIT_ROWS rows (a file: its writer's queue then stays bounded).
    """
    rec = recording or rr.get_data_recording()
    if rec is None:
        rec = rr.RecordingStream(trial_application(trial.meta.id), recording_id=trial.meta.id)
        rec.send_recording_name(trial.meta.id)
    if blueprint is not None:
        from ftlog.blueprints import get  # noqa: PLC0415 - the layouts need this module's entities

        rec.send_blueprint(get(blueprint, [trial]))
    sender = Sender(rec, wait=wait)
    sender.send(trial)
    sender.finish(trial)
    return rec


def log_one(trials: Sequence[Trial], rec: rr.RecordingStream) -> None:
    """Log the one trial of a recording of a per-trial view (ftlog.view.views), its layout sent apart."""
    (trial,) = trials
    log_trial(trial, rec, blueprint=None)


__all__ = [
    "Sender",
    "log_geometry",
    "log_trial",
    "time_columns",
]
