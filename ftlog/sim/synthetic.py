"""Seeded synthetic trials of the paper's protocol (an analytic model, not physics), for tests and demos."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ftlog.core.schema import Counts, Offset, Source, Trial, TrialMeta

PUSH_FORCE = 30.0  # N, the paper's admittance set point
RATE = 100.0  # Hz
NOISE = (0.5, 0.03)  # FT-150 noise: N, N·m (taken as 3 sigma)
RESOLUTION = (0.2, 0.02)  # FT-150 resolution: N, N·m
START_NS = 1_528_000_000_000_000_000  # an absolute start time (2018), for stamp_ns


def ft150(wrench: npt.NDArray[np.float64], rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """Return an (N, 6) wrench as the FT-150 reads it: its noise (as 3 sigma), then its resolution."""
    sigma = np.array([NOISE[0]] * 3 + [NOISE[1]] * 3) / 3.0
    resolution = np.array([RESOLUTION[0]] * 3 + [RESOLUTION[1]] * 3)
    noisy = wrench + rng.normal(0.0, 1.0, wrench.shape) * sigma
    read: npt.NDArray[np.float64] = np.round(noisy / resolution) * resolution + 0.0  # + 0.0: no -0.0
    return read


def make_trial(
    *,
    shape_sides: int = 4,
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
    seed: int = 0,
    rate: float = RATE,
    duration: float = 12.0,
    contact_time: float = 2.0,
    approach_speed: float = 0.01,
    settle_tau: float = 0.15,
    ring_hz: float = 3.0,
    noise: bool = True,
    trial_id: str | None = None,
) -> Trial:
    """Return one synthetic push trial: approach, contact, transient, 30 N steady push.

    `offset` is (x m, y m, angle rad) of the peg from the hole. The moments follow r x F of a
    push at the offset (+x gives +My, +y gives -Mx), the lateral forces a small fraction of the
    push against the offset, Mz the angle. Ground truth goes into `meta.user`.
    """
    rng = np.random.default_rng(seed)
    n = round(duration * rate)
    t = np.arange(n, dtype=np.float64) / rate
    tc = contact_time + rng.uniform(-0.05, 0.05)
    after = np.clip(t - tc, 0.0, None)
    touching = t >= tc
    damp = np.exp(-after / settle_tau)
    step = np.where(touching, 1.0 - damp * np.cos(2 * np.pi * ring_hz * after), 0.0)
    bump = np.where(touching, damp * np.sin(2 * np.pi * ring_hz * after), 0.0)
    x, y, angle = (float(v) for v in offset)
    fz = -PUSH_FORCE * step
    fx = -0.8 * PUSH_FORCE * x / 0.0085 * 0.1 * step + 2.0 * np.sign(x) * bump
    fy = -0.8 * PUSH_FORCE * y / 0.0085 * 0.1 * step + 2.0 * np.sign(y) * bump
    mx = y * fz
    my = -x * fz
    mz = -0.05 * angle / np.deg2rad(10.0) * step
    wrench = np.column_stack([fx, fy, fz, mx, my, mz]) + 0.0
    if noise:
        wrench = ft150(wrench, rng)
    height = np.where(touching, 0.0, approach_speed * (tc - t))
    settle = tc + settle_tau * np.log(1.0 / 0.02)
    columns = {
        "t": t,
        "cont": np.arange(n, dtype=np.int64),
        "stamp_ns": START_NS + seed * 60_000_000_000 + np.round(t * 1e9).astype(np.int64),
        **{
            name: np.ascontiguousarray(wrench[:, i])
            for i, name in enumerate(("Fx", "Fy", "Fz", "Mx", "My", "Mz"))
        },
        "Px": np.full(n, x),
        "Py": np.full(n, y),
        "Pz": height,
        "Az": np.full(n, angle),
    }
    meta = TrialMeta(
        id=trial_id or f"synthetic-n{shape_sides}-s{seed}",
        shape_sides=shape_sides,
        offset=Offset(x, y, angle),
        clearance=0.0005,
        sensor_frame="ft150",
        sample_rate=rate,
        source=Source(format="synthetic", notes=["analytic model of ftlog.sim.synthetic"]),
        counts=Counts(read={"synthetic": n}, written=n),
        user={
            "synthetic": True,
            "seed": seed,
            "true_contact_time": float(tc),
            "true_settling_time": float(settle),
        },
    )
    return Trial(columns, meta)
