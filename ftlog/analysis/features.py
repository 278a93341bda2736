"""The paper's features: frame means of samples l..u of some F/T channels, scaled per channel (Eq. 1)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ftlog.core.schema import TIME, WRENCH, Trial, TrialMeta
from ftlog.core.vocab import DEFAULT_CHANNELS
from ftlog.errors import OptionsError

Array = np.ndarray[Any, Any]


@dataclass(frozen=True)
class FeatureParams:
    """Which samples and channels make the features.

    Samples with index `l` to `u` (inclusive, counted from the trial's first sample, or from the
    contact onset when `relative_to` is "contact") are split into m = (u - l + 1) // d frames of
    `d` samples (a remainder is left out, as (1000 - 200 + 1) / 800 in the paper's Table 1) and
    each frame is averaged, per channel.
    """

    d: int = 50
    l: int = 200  # noqa: E741 - the paper's name
    u: int = 1000
    channels: tuple[str, ...] = DEFAULT_CHANNELS
    relative_to: str = "start"

    def __post_init__(self) -> None:
        if self.d < 1 or self.l < 0 or self.u < self.l:
            got = f"d={self.d}, l={self.l}, u={self.u}"
            raise OptionsError(f"features need d >= 1 and 0 <= l <= u, got {got}")
        if (self.u - self.l + 1) // self.d < 1:
            raise OptionsError(f"samples {self.l}..{self.u} hold no frame of d={self.d} samples")
        unknown = [c for c in self.channels if c not in WRENCH]
        if unknown or not self.channels:
            raise OptionsError(f"feature channels must be among {', '.join(WRENCH)}, got {unknown or 'none'}")
        if self.relative_to not in ("start", "contact"):
            raise OptionsError(f"relative_to must be start or contact, got {self.relative_to!r}")

    @property
    def frames(self) -> int:
        """Return m, the number of frames per channel."""
        return (self.u - self.l + 1) // self.d

    def names(self) -> list[str]:
        """Return the feature names: channel and frame, e.g. Fx_0."""
        return [f"{c}_{k}" for c in self.channels for k in range(self.frames)]

    def to_dict(self) -> dict[str, Any]:
        """Return the parameters as plain data."""
        data = asdict(self)
        data["channels"] = list(self.channels)
        return data


def window(trial: Trial, params: FeatureParams) -> tuple[int, int]:
    """Return the rows of the samples l..u the features look at: the first, and one past the last.

    They count from the trial's first sample, or from its contact onset (`relative_to`).
    """
    first = 0
    if params.relative_to == "contact":
        onset = trial.meta.phase_boundaries.get("contact")
        if onset is None:
            raise OptionsError(
                f"{trial.meta.id}: features relative to contact need its onset (ftlog segment)"
            )
        first = int(np.searchsorted(np.asarray(trial[TIME]), onset))
    start = first + params.l
    return start, start + params.frames * params.d


@dataclass(frozen=True)
class Featured:
    """A trial reduced where it was read to what an experiment needs: metadata, length, feature vectors."""

    meta: TrialMeta
    samples: int
    vectors: Mapping[FeatureParams, Array]

    def __len__(self) -> int:
        return self.samples


def featured(trial: Trial, params: Iterable[FeatureParams]) -> Featured:
    """Return a trial's metadata and length, with its feature vector for each of `params` it can give."""
    vectors = {}
    for p in params:
        try:
            vectors[p] = features(trial, p)
        except OptionsError:  # too short, or no contact onset: the measurements that need it say so
            continue
    return Featured(trial.meta, len(trial), vectors)


def features(trial: Trial | Featured, params: FeatureParams) -> Array:
    """Return one trial's feature vector (channels x frames, channel-major)."""
    if isinstance(trial, Featured):
        if params not in trial.vectors:
            raise OptionsError(f"{trial.meta.id}: {len(trial)} samples hold no features {params}")
        return trial.vectors[params]
    start, stop = window(trial, params)
    if stop > len(trial):
        raise OptionsError(
            f"{trial.meta.id}: {len(trial)} samples, but the features need samples {params.l}..{params.u}"
            + (" after contact" if params.relative_to == "contact" else "")
        )
    block = np.column_stack([np.asarray(trial[c])[start:stop] for c in params.channels])
    frames = block.reshape(params.frames, params.d, len(params.channels)).mean(axis=1)
    return np.ascontiguousarray(frames.T.ravel())


def feature_matrix(trials: Sequence[Trial | Featured], params: FeatureParams) -> Array:
    """Return the features of many trials, one row each."""
    if not trials:
        raise OptionsError("no trials to take features from")
    return np.vstack([features(t, params) for t in trials])


def __getattr__(name: str) -> Any:  # noqa: ANN401 - model files of ftlog 0.1 name the scaler here
    if name == "ChannelMaxAbs":
        from ftlog.analysis.scaling import ChannelMaxAbs  # noqa: PLC0415 - scikit-learn loads only for models

        return ChannelMaxAbs
    msg = f"module 'ftlog.analysis.features' has no attribute {name!r}"
    raise AttributeError(msg)


__all__ = ["DEFAULT_CHANNELS", "FeatureParams", "feature_matrix", "features", "window"]
