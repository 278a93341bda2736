"""Rerun layouts of ftlog as code: functions that return `rerun.blueprint.Blueprint` objects."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import rerun.blueprint as rrb

from ftlog.core.schema import Trial
from ftlog.errors import OptionsError

from .overview import extent_of, overview_blueprint, shapes_of, span_of
from .policy import policy_blueprint
from .sim import sim_blueprint
from .trial import trial_blueprint

# Each layout is fitted to the trials it shows: the trial layout to the first (one recording
# each), the overview to all of them (one recording comparing them), sim to a replay, policy to
# a closed-loop episode.
BLUEPRINTS: dict[str, Callable[[Sequence[Trial]], rrb.Blueprint]] = {
    "trial": lambda trials: trial_blueprint(trials[0] if trials else None),
    "overview": lambda trials: overview_blueprint(shapes_of(trials), extent_of(trials), span_of(trials)),
    "sim": lambda trials: sim_blueprint(trials[0].duration if trials else None),
    "policy": lambda _trials: policy_blueprint(),
}


def get(name: str, trials: Sequence[Trial] = ()) -> rrb.Blueprint:
    """Return the blueprint called `name`, fitted to `trials` when given."""
    if name not in BLUEPRINTS:
        raise OptionsError(f"unknown blueprint {name!r}; known: {', '.join(sorted(BLUEPRINTS))}")
    return BLUEPRINTS[name](trials)


__all__ = ["BLUEPRINTS", "get", "overview_blueprint", "policy_blueprint", "sim_blueprint", "trial_blueprint"]
