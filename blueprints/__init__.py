"""Rerun layouts of ftlog as code: functions that return `rerun.blueprint.Blueprint` objects."""

from __future__ import annotations

from collections.abc import Callable

import rerun.blueprint as rrb

from ftlog.errors import OptionsError
from ftlog.schema import Trial

from .trial import trial_blueprint

BLUEPRINTS: dict[str, Callable[[Trial | None], rrb.Blueprint]] = {"trial": trial_blueprint}


def get(name: str, trial: Trial | None = None) -> rrb.Blueprint:
    """Return the blueprint called `name`, fitted to `trial` when given."""
    if name not in BLUEPRINTS:
        raise OptionsError(f"unknown blueprint {name!r}; known: {', '.join(sorted(BLUEPRINTS))}")
    return BLUEPRINTS[name](trial)


__all__ = ["BLUEPRINTS", "get", "trial_blueprint"]
