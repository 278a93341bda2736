"""The policy's random anchor: from a turned start it turns at random as well as moving."""

import math

import pytest

from ftlog.labels import T2_CLASSES
from ftlog.sim.policy import TURNS, PolicyParams, run_episode


@pytest.mark.parametrize("degrees", [0.0, 3.0])
def test_the_random_anchor_turns_only_from_a_turned_start(degrees):
    params = PolicyParams(angle=math.radians(degrees), max_actions=4)
    episode = run_episode(None, None, shape=4, seed=1, params=params)
    acted = episode.steps[:-1]  # the last push ends the episode: no answer after it
    assert len(acted) == 4
    if not degrees:
        assert all(s.t2 is None for s in acted)
        assert all(s.angle == 0.0 for s in episode.steps)
        return
    assert {s.t2 for s in acted} <= set(T2_CLASSES)
    for step, after in zip(acted, episode.steps[1:], strict=True):
        assert after.angle == pytest.approx(step.angle + TURNS[step.t2] * params.turn)
