"""The simulator's version, stamped on each simulated trial, and the check that trials do not mix versions."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from typing import Any

from ftlog.core.schema import TrialMeta

# Raised whenever a change to the scene, the contact model or the protocol changes what a
# simulated trial reads; trials of different versions do not measure the same thing.
SIM_VERSION = 2  # 2: a firm grasp on a compliant contact, a bed of spheres (#17)
SIMULATED = "mujoco"  # the source format of a simulated trial
UNVERSIONED = "unstamped"  # simulated before ftlog stamped versions


def stamp(mujoco_version: str) -> dict[str, Any]:
    """Return what a simulated trial records of the simulator that made it (under meta.user)."""
    return {"version": SIM_VERSION, "mujoco": mujoco_version}


def version_of(meta: TrialMeta) -> str | None:
    """Return a trial's simulator version as text (None: not simulated)."""
    if meta.source.format != SIMULATED:
        return None
    made = meta.user.get("simulator")
    if isinstance(made, dict) and made.get("version") is not None:
        return str(made["version"])
    return UNVERSIONED


def mixed(metas: Iterable[TrialMeta]) -> str | None:
    """Return a one-line warning when simulated trials of several simulator versions are together."""
    counts = Counter(v for v in map(version_of, metas) if v is not None)
    if len(counts) < 2:
        return None
    listed = ", ".join(
        f"{n} unstamped (made before versions were stamped)" if v == UNVERSIONED else f"{n} of version {v}"
        for v, n in sorted(counts.items())
    )
    return (
        f"WARNING: simulated trials of {len(counts)} simulator versions are mixed ({listed}): they do not "
        f"measure the same physics; simulate them again with this ftlog (version {SIM_VERSION}) or pass "
        "only one version's trials"
    )
