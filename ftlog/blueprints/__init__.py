"""Rerun layouts of ftlog as code: functions that return `rerun.blueprint.Blueprint` objects."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import rerun.blueprint as rrb

from ftlog.core.schema import Trial
from ftlog.errors import OptionsError

from .compare import compare_blueprint
from .overview import extent_of, overview_blueprint, shapes_of
from .policy import policy_blueprint
from .sim import sim_blueprint
from .trial import trial_blueprint

# Each layout is fitted to the trials it shows: the trial layout to the first (one recording
# each), the overview to all of them (one recording comparing them), sim to a replay, policy to
# a closed-loop episode.
# `listed`: the recording shares its file with others (the layout opens the list of recordings).
BLUEPRINTS: dict[str, Callable[[Sequence[Trial], bool], rrb.Blueprint]] = {
    "trial": lambda trials, listed: trial_blueprint(trials[0] if trials else None, listed=listed),
    "overview": lambda trials, _listed: overview_blueprint(shapes_of(trials), extent_of(trials)),
    "compare": lambda trials, _listed: compare_blueprint(trials),
    "sim": lambda _trials, listed: sim_blueprint(listed=listed),
    "policy": lambda _trials, _listed: policy_blueprint(),
}


def get(name: str, trials: Sequence[Trial] = (), *, listed: bool = False) -> rrb.Blueprint:
    """Return the blueprint called `name`, fitted to `trials` when given (`listed`: one of several)."""
    if name not in BLUEPRINTS:
        raise OptionsError(f"unknown blueprint {name!r}; known: {', '.join(sorted(BLUEPRINTS))}")
    return BLUEPRINTS[name](trials, listed)


__all__ = [
    "BLUEPRINTS",
    "compare_blueprint",
    "get",
    "overview_blueprint",
    "policy_blueprint",
    "sim_blueprint",
    "trial_blueprint",
]
