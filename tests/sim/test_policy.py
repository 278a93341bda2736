"""The policy: its random anchor turns from a turned start; a yielding wrist lets the hole turn the peg."""

import math

import pytest

from ftlog.analysis.labels import T2_CLASSES
from ftlog.errors import OptionsError
from ftlog.sim import Protocol, SceneParams, simulate
from ftlog.sim.policy import TURNS, PolicyParams, run_episode


@pytest.mark.parametrize("degrees", [0.0, 3.0])
def test_the_random_anchor_turns_only_from_a_turned_start(degrees):
    params = PolicyParams(angle=math.radians(degrees), max_actions=4, yielding=False)  # turns by actions only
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


@pytest.mark.parametrize("shape", [5, 6])
def test_a_turned_peg_over_the_hole_yields_to_the_edges_under_yaw_admittance(shape):
    """At the centre, the edges turn a 3-degree peg back: held, it stays on top; yielding, it drops in."""
    turned = (0.0, 0.0, math.radians(3.0))
    scene = SceneParams(shape_sides=shape)
    held = simulate(turned, scene=scene, protocol=Protocol(duration=2.2))
    yielded = simulate(turned, scene=scene, protocol=Protocol(duration=2.2, turn_damping=4.3))
    assert not held.meta.user["entered_hole"]
    assert math.degrees(held["Az"][-1]) == pytest.approx(3.0, abs=0.2)
    assert held["Mz"][-20:].mean() > 0.2  # the edges' torque, read by the sensor: the turn's sign
    assert yielded.meta.user["entered_hole"]
    assert math.degrees(yielded["Az"][-1]) < 2.8  # it turned back toward the hole
    assert yielded.meta.user["protocol"]["turn_damping"] == 4.3


def test_a_yielding_policy_starts_each_action_where_the_peg_turned_to():
    params = PolicyParams(angle=math.radians(3.0), max_actions=2, yielding=True, start_offset=0.0005)
    episode = run_episode(None, None, shape=4, seed=1, params=params)
    first, second = episode.steps[0], episode.steps[1]
    turned_to = float(episode.pushes[0]["Az"][-1])
    assert turned_to < first.angle - math.radians(0.05)  # the square at 0.5 mm turns back by ~0.1 degree
    assert second.angle == pytest.approx(turned_to + TURNS[first.t2 or "don't rotate"] * params.turn)


def test_the_protocol_refuses_a_negative_turn_damping():
    with pytest.raises(OptionsError, match="turn_damping"):
        Protocol(turn_damping=-1.0)


def test_a_replay_refuses_a_turn_damping_it_would_ignore():
    with pytest.raises(OptionsError, match="turn_damping"):
        simulate(protocol=Protocol(duration=0.2, turn_damping=4.3), follow=lambda _t: (0.0, 0.0, 0.0))
