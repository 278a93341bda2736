"""Contact phases from F/T alone: onset (non-contact -> transient), settling (-> steady) and contact loss."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any, ClassVar, Protocol, Self

import numpy as np

from ftlog.core.schema import FORCE, PHASE, TIME, Trial
from ftlog.core.tare import TARES, rest_of
from ftlog.core.vocab import CONTACT_AT_START, NEVER_SETTLED, NO_CONTACT, OK, STATUSES
from ftlog.errors import OptionsError

Array = np.ndarray[Any, Any]

# What a segmentation found (OK and the other statuses) is declared in ftlog.core.vocab.
BOUNDARIES = ("contact", "settled", "loss")


@dataclass
class Segmentation:
    """The phases of one trial: boundary times (s, on the trial's own `t`), status and confidence.

    `phase` holds one value per sample (0 non-contact, 1 transient, 2 steady). `noise` is the
    force noise floor (N, std of the deviation from rest) read off the pre-contact part.
    """

    trial_id: str
    method: str
    status: str
    contact: float | None
    settled: float | None
    loss: float | None
    confidence: float
    noise: float
    phase: Array = field(repr=False)
    tare: list[float] | None = None  # N: the bias subtracted (Fx, Fy, Fz)
    zeroed: float | None = None  # s: where a sensor that zeroed itself came to rest

    def boundaries(self) -> dict[str, float]:
        """Return the boundaries that were found, by name."""
        found = {"contact": self.contact, "settled": self.settled, "loss": self.loss}
        return {k: v for k, v in found.items() if v is not None}

    def row(self) -> dict[str, Any]:
        """Return the result as one flat table row (no per-sample phases)."""
        return {
            "trial": self.trial_id,
            "method": self.method,
            "status": self.status,
            **{name: getattr(self, name) for name in BOUNDARIES},
            "confidence": round(self.confidence, 4),
            "noise": round(self.noise, 4),
            "tare": round(float(np.linalg.norm(self.tare)), 3) if self.tare is not None else None,
        }


class Segmenter(Protocol):
    """What `segment` needs of a method: fit to a trial, predict its phases."""

    name: str

    def fit(self, trial: Trial) -> Segmenter:
        """Segment one trial."""
        ...

    def predict(self) -> Segmentation:
        """Return the segmentation of the trial fitted."""
        ...


def _floor(dev: Array, rows: Array, default: float) -> tuple[float, float]:
    """Return the rest level and noise (std) of the deviation over the pre-contact rows."""
    if len(rows) < 5:  # too short to measure: the sensor's own noise
        return (float(dev[rows].mean()) if len(rows) else 0.0), default
    return float(dev[rows].mean()), max(float(dev[rows].std()), 1e-3)


def _runs_start(mask: Array, length: int) -> int | None:
    """Return the first index that starts `length` True values in a row, or None."""
    if length <= 1:
        hits = np.flatnonzero(mask)
        return int(hits[0]) if len(hits) else None
    csum = np.r_[0, np.cumsum(mask, dtype=np.int64)]
    full = np.flatnonzero(csum[length:] - csum[:-length] == length)
    return int(full[0]) if len(full) else None


def _rolling(values: Array, window: int) -> tuple[Array, Array]:
    """Return the std and the least-squares slope (per sample) of every `window` samples from each start."""
    n = len(values) - window + 1
    x = np.arange(window, dtype=np.float64) - (window - 1) / 2
    c1 = np.r_[0.0, np.cumsum(values)]
    c2 = np.r_[0.0, np.cumsum(values * values)]
    ci = np.r_[0.0, np.cumsum(values * np.arange(len(values)))]
    s1 = c1[window : window + n] - c1[:n]
    s2 = c2[window : window + n] - c2[:n]
    si = ci[window : window + n] - ci[:n]
    mean = s1 / window
    std = np.sqrt(np.maximum(s2 / window - mean * mean, 0.0))
    # sum((i - start - centre) * v) = si - (start + centre) * s1
    centre = np.arange(n) + (window - 1) / 2
    slope = (si - centre * s1) / float(np.sum(x * x))
    return std, slope


@dataclass
class _Fitted:
    """What both segmenters share: the parameters of rest and noise, fit/predict/params.

    `baseline`, `start_force`, `noise`, `tare`, `max_bias` and `min_bias` say how the rest level,
    the noise floor and the bias are read (see ftlog.core.tare); `k_on`, `min_force` and
    `settle_band` are the onset threshold and the steady band, as each method's docstring tells.
    """

    name: ClassVar[str] = ""
    baseline: float = 0.3
    k_on: float = 6.0
    min_force: float = 0.5
    settle_band: float = 1.0
    start_force: float = 5.0
    noise: float = 0.5
    tare: str | bool = "auto"  # 'auto', 'on', 'off' (True and False: 'on' and 'off')
    max_bias: float = 15.0  # N: a flat start further from zero is a press (half the paper's 30 N push)
    min_bias: float = 0.5  # N: a flat start nearer to zero is left as it is (a tared sensor)

    def __post_init__(self) -> None:
        if isinstance(self.tare, bool):  # tare=True / False, as before 'auto'
            self.tare = "on" if self.tare else "off"
        if self.tare not in TARES:
            raise OptionsError(f"tare {self.tare!r}: choose one of {', '.join(TARES)}")

    def fit(self, trial: Trial) -> Self:
        """Segment `trial`; `predict` returns the result."""
        self._result = self._segment(trial)
        return self

    def predict(self) -> Segmentation:
        """Return the segmentation of the trial given to `fit`."""
        result: Segmentation | None = getattr(self, "_result", None)
        if result is None:
            raise OptionsError("fit a trial before predict")
        return result

    def params(self) -> dict[str, Any]:
        """Return the parameters as plain data."""
        return asdict(self)

    def _segment(self, trial: Trial) -> Segmentation:
        raise NotImplementedError

    def _start(self, trial: Trial) -> tuple[Array, Array, float, float, dict[str, Any], Segmentation | None]:
        """Return t, the deviation, its rest and noise, the result's fields, and a contact at the start.

        A start that pushes harder than `start_force` N is contact at the start, unless it is a
        tared bias; a flat one (it could be a bias) never with full confidence.
        """
        rest = rest_of(trial, baseline=self.baseline, start_force=self.start_force, tare=str(self.tare),
                       max_bias=self.max_bias, min_bias=max(self.min_bias, 0.0),
                       still=max(1.0, 2 * self.noise))  # fmt: skip
        level, floor = _floor(rest.dev, rest.rows, self.noise)
        phase = np.zeros(len(rest.t), dtype=np.int8)
        common: dict[str, Any] = {
            "trial_id": trial.meta.id,
            "method": self.name,
            "noise": floor,
            "phase": phase,
            "tare": None if rest.tare is None else [float(b) for b in rest.tare],
            "zeroed": rest.zeroed,
        }
        if rest.tare is not None or self.tare == "on" or rest.head <= self.start_force:
            return rest.t, rest.dev, level, floor, common, None
        phase[:] = 1
        sure = (
            min(0.95, rest.head / (2 * self.max_bias))
            if rest.flat
            else min(1.0, rest.head / (2 * self.start_force))
        )
        pressed = Segmentation(status=CONTACT_AT_START, contact=float(rest.t[0]), settled=None, loss=None,
                               confidence=sure, **common)  # fmt: skip
        return rest.t, rest.dev, level, floor, common, pressed


@dataclass
class ThresholdSegmenter(_Fitted):
    """Thresholds with hysteresis on the force deviation, and settling from a rolling spread and slope.

    - The first `baseline` s before the force moves (see `_deviation`) are free of contact: their
      spread is the noise floor (`noise` N, the FT-150's, when there are under 5 of them).
    - Onset: the deviation stays above `k_on` x noise (at least `min_force` N) for `hold_on` s;
      the onset is the last sample before that still under `k_off` x noise (the hysteresis band).
    - Settling: every `settle_window` s window from there on has a spread under
      `settle_spread` N (or 2 x noise) and a slope under `settle_slope` N/s, for `settle_hold` s;
      then it is moved back to where the smoothed deviation entered `settle_band` N of the
      steady level (a tenth of the contact force when that is less, but not under 2 x noise).
    - Loss: the deviation under `k_off` x noise (at least `min_force` / 2) for `loss_hold` s.
    - Contact at the start: the first `baseline` s already push harder than `start_force` N
      (unless it is a bias: see `tare`).
    """

    k_off: float = 3.0
    hold_on: float = 0.03
    settle_window: float = 0.3
    settle_spread: float = 1.0
    settle_slope: float = 4.0
    settle_hold: float = 0.3
    smooth: float = 0.05
    loss_hold: float = 0.1
    name: ClassVar[str] = "threshold"

    def _samples(self, seconds: float, dt: float) -> int:
        return max(1, round(seconds / dt))

    def _segment(self, trial: Trial) -> Segmentation:
        t, dev, rest, noise, result, pressed = self._start(trial)
        if pressed is not None:
            return pressed
        n = len(t)
        dt = float(np.median(np.diff(t))) if n > 1 else 0.01
        phase = result["phase"]
        on = rest + max(self.k_on * noise, self.min_force)
        off = rest + max(self.k_off * noise, self.min_force / 2)
        first = _runs_start(dev > on, self._samples(self.hold_on, dt))
        if first is None:
            margin = (on - float(dev.max())) / max(on - rest, 1e-9)
            return Segmentation(status=NO_CONTACT, contact=None, settled=None, loss=None,
                                confidence=float(np.clip(margin, 0.0, 1.0)), **result)  # fmt: skip
        quiet = np.flatnonzero(dev[:first] <= off)
        onset = int(quiet[-1]) + 1 if len(quiet) else 0
        # Contact loss: back under the lower threshold for loss_hold, after the onset.
        after = _runs_start(dev[first:] <= off, self._samples(self.loss_hold, dt))
        end = first + after if after is not None else n
        jump = float(np.median(dev[first : min(end, first + self._samples(0.1, dt))])) - rest
        onset_conf = float(np.clip(jump / (2 * (on - rest)), 0.0, 1.0))
        settled = self._settling(dev[onset:end], dt, rest, noise)
        phase[onset:end] = 1
        loss = float(t[end]) if end < n else None
        if settled is None:
            return Segmentation(status=NEVER_SETTLED, contact=float(t[onset]), settled=None, loss=loss,
                                confidence=onset_conf, **result)  # fmt: skip
        k, held = settled
        phase[onset + k : end] = 2
        return Segmentation(status=OK, contact=float(t[onset]), settled=float(t[onset + k]), loss=loss,
                            confidence=min(onset_conf, held), **result)  # fmt: skip

    def _settling(self, dev: Array, dt: float, rest: float, noise: float) -> tuple[int, float] | None:
        """Return the index where `dev` settles and the share of the rest that stays steady."""
        window = self._samples(self.settle_window, dt)
        hold = self._samples(self.settle_hold, dt)
        if len(dev) < window + hold:
            return None
        std, slope = _rolling(dev, window)
        steady = (std <= self.settle_spread) & (np.abs(slope) / dt <= self.settle_slope)
        start = _runs_start(steady, hold)
        if start is None:
            return None
        level = float(np.median(dev[start : start + window + hold]))
        # The band: settle_band N, narrower for light contacts (a tenth of the contact force,
        # not under twice the noise).
        band = min(self.settle_band, max(0.1 * (level - rest), 2 * noise))
        width = self._samples(self.smooth, dt)
        smooth = np.convolve(dev, np.ones(width) / width, mode="same")
        outside = np.flatnonzero(np.abs(smooth[: start + 1] - level) > band)
        k = int(outside[-1]) + 1 if len(outside) else 0
        held = float(np.mean(np.abs(smooth[k:] - level) <= band))
        return k, held


@dataclass
class RupturesSegmenter(_Fitted):
    """The baseline: change points of the force deviation by ruptures (Pelt search, l2 cost).

    The penalty is `penalty` x noise^2 x log(n); the onset is the first segment whose mean is
    above `k_on` x noise (at least `min_force` N), settling the first segment after it whose
    mean is within `settle_band` N of the last contact segment's, lasting `min_steady` s or
    more (else the trial never settled). Noise, tare and the contact
    at the start are read as ThresholdSegmenter does.
    """

    penalty: float = 8.0
    min_size: int = 3
    jump: int = 1
    min_steady: float = 0.3
    name: ClassVar[str] = "ruptures"

    def _segment(self, trial: Trial) -> Segmentation:
        import ruptures  # noqa: PLC0415 - the baseline only

        t, dev, rest, noise, result, pressed = self._start(trial)
        if pressed is not None:
            return pressed
        n = len(t)
        phase = result["phase"]
        # KernelCPD with a linear kernel is Pelt's penalized search with the l2 cost, in C.
        algo = ruptures.KernelCPD(kernel="linear", min_size=self.min_size, jump=self.jump).fit(dev)
        ends = algo.predict(pen=self.penalty * noise**2 * math.log(max(n, 2)))
        starts = [0, *ends[:-1]]
        means = np.array([dev[a:b].mean() for a, b in zip(starts, ends, strict=True)])
        on = rest + max(self.k_on * noise, self.min_force)
        touching = np.flatnonzero(means > on)
        if not len(touching):
            return Segmentation(status=NO_CONTACT, contact=None, settled=None, loss=None,
                                confidence=1.0, **result)  # fmt: skip
        first = int(touching[0])
        # The contact lasts while the segments stay above the threshold.
        below = np.flatnonzero(means[first:] <= on)
        last = first + int(below[0]) - 1 if len(below) else len(means) - 1
        level = means[last]
        onset, end = starts[first], ends[last]
        phase[onset:end] = 1
        loss = float(t[end]) if end < n else None
        near = [
            i
            for i in range(first, last + 1)
            if np.all(np.abs(means[i : last + 1] - level) <= self.settle_band)
        ]
        dt = float(np.median(np.diff(t))) if n > 1 else 0.01
        if not near or (ends[last] - starts[near[0]]) * dt < self.min_steady:
            return Segmentation(status=NEVER_SETTLED, contact=float(t[onset]), settled=None, loss=loss,
                                confidence=0.5, **result)  # fmt: skip
        settle = starts[near[0]]
        phase[settle:end] = 2
        return Segmentation(status=OK, contact=float(t[onset]), settled=float(t[settle]), loss=loss,
                            confidence=1.0, **result)  # fmt: skip


METHODS: dict[str, type[ThresholdSegmenter | RupturesSegmenter]] = {
    "threshold": ThresholdSegmenter,
    "ruptures": RupturesSegmenter,
}


def segmenter(method: str = "threshold", **params: Any) -> ThresholdSegmenter | RupturesSegmenter:  # noqa: ANN401
    """Return the segmenter of `method` with some parameters changed (unknown ones are refused)."""
    if method not in METHODS:
        raise OptionsError(f"unknown segmentation method {method!r}; known: {', '.join(METHODS)}")
    cls = METHODS[method]
    known = set(cls.__dataclass_fields__)
    unknown = sorted(set(params) - known)
    if unknown:
        raise OptionsError(
            f"{method} takes no parameter {unknown[0]!r}; it takes: {', '.join(sorted(known))}"
        )
    return cls(**params)


def segment(trial: Trial, method: str = "threshold", **params: Any) -> Segmentation:  # noqa: ANN401
    """Return the phases of one trial."""
    return segmenter(method, **params).fit(trial).predict()


def apply(trial: Trial, result: Segmentation, *, params: dict[str, Any] | None = None) -> Trial:
    """Return the trial with its `phase` column, boundaries and segmentation report in the metadata.

    With a tare, the pre-contact mean is subtracted from the forces (and recorded).
    """
    meta = replace(trial.meta, phase_boundaries=result.boundaries(), user=dict(trial.meta.user))
    meta.user["segmentation"] = {
        "method": result.method,
        "status": result.status,
        "confidence": result.confidence,
        "noise": result.noise,
        "params": params or {},
        **({"tare": result.tare} if result.tare is not None else {}),
    }
    columns: dict[str, Array] = {PHASE: result.phase}
    if result.tare is not None:
        columns.update({c: np.asarray(trial[c]) - b for c, b in zip(FORCE, result.tare, strict=True)})
    return trial.with_columns(**columns).with_meta(meta)


def align(trial: Trial) -> Trial:
    """Return the trial re-timed so that t = 0 at its contact onset (boundaries shifted too)."""
    onset = trial.meta.phase_boundaries.get("contact")
    if onset is None:
        raise OptionsError(f"{trial.meta.id}: no contact onset to align at (segment it first)")
    meta = replace(
        trial.meta,
        phase_boundaries={k: v - onset for k, v in trial.meta.phase_boundaries.items()},
        user={**trial.meta.user, "aligned_at": onset},
    )
    return trial.with_columns(**{TIME: np.asarray(trial[TIME]) - onset}).with_meta(meta)


__all__ = [
    "BOUNDARIES",
    "METHODS",
    "STATUSES",
    "RupturesSegmenter",
    "Segmentation",
    "Segmenter",
    "ThresholdSegmenter",
    "align",
    "apply",
    "segment",
    "segmenter",
]
