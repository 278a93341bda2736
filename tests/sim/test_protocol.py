"""The simulated protocol shows the qualitative facts of the real data (short, noise-free trials)."""

import numpy as np
import pytest

from ftlog.converters import read
from ftlog.errors import OptionsError
from ftlog.export import export
from ftlog.sim import SHAPES, Protocol, SceneParams, simulate

SHORT = Protocol(duration=1.5, noise=False)


def steady(trial, samples=30):
    return trial.wrench[-samples:].mean(axis=0)


@pytest.mark.parametrize("shape", [3, 4, 5, 6, 200])
def test_pushes_with_30_newtons_and_a_centred_peg_drops_in(shape):
    off = simulate((0.003, 0.0, 0.0), scene=SceneParams(shape_sides=shape), protocol=SHORT)
    assert steady(off)[2] == pytest.approx(-30.0, abs=1.0)  # FT-150 convention: pushing down reads -30 N
    assert off.meta.user["entered_hole"] is False
    centred = simulate((0.0, 0.0, 0.0), scene=SceneParams(shape_sides=shape), protocol=SHORT)
    assert centred.meta.user["entered_hole"] is True
    assert centred["Pz"][-1] < -0.015  # the bottom of a 20 mm deep hole
    assert off.meta.user["true_contact_time"] == pytest.approx(0.15, abs=0.03)  # 3 mm at 20 mm/s
    settle = off.meta.user["true_settling_time"]
    assert settle is not None
    assert off.meta.user["true_contact_time"] < settle < 1.0
    phases = off["t"] < off.meta.user["true_contact_time"]
    assert np.all(np.abs(off["Fz"][phases]) < 0.5)  # non-contact, then transient, then steady


@pytest.mark.parametrize(("offset", "channel", "sign"), [
    ((0.003, 0.0), "My", 1), ((-0.003, 0.0), "My", -1), ((0.0, 0.003), "Mx", -1), ((0.0, -0.003), "Mx", 1),
])  # fmt: skip
def test_moment_signs_follow_the_offset(offset, channel, sign):
    trial = simulate((*offset, 0.0), scene=SceneParams(shape_sides=4), protocol=SHORT)
    moments = dict(zip(("Mx", "My", "Mz"), steady(trial)[3:], strict=True))
    assert np.sign(moments[channel]) == sign
    assert abs(moments[channel]) > 0.05  # 30 N at a lever of a few mm
    other = "Mx" if channel == "My" else "My"
    assert abs(moments[other]) < 0.2 * abs(moments[channel])


def test_noise_and_resolution_of_the_ft150():
    clean = simulate((0.003, 0.0, 0.0), protocol=SHORT)
    noisy = simulate((0.003, 0.0, 0.0), protocol=Protocol(duration=1.5, seed=3))
    assert np.allclose(np.round(noisy["Fz"] / 0.2) * 0.2, noisy["Fz"])  # 0.2 N steps
    assert 0.05 < np.std(noisy["Fx"][:10] - clean["Fx"][:10]) < 0.5
    again = simulate((0.003, 0.0, 0.0), protocol=Protocol(duration=1.5, seed=3))
    assert again == noisy  # seeded


def test_simulated_trial_survives_every_format(tmp_path):
    trial = simulate((0.0015, -0.003, np.radians(5)), protocol=Protocol(duration=1.0, seed=1))
    assert trial.meta.shape_sides == 4
    assert trial.meta.offset.x == pytest.approx(0.0015)
    assert trial["Az"][0] == pytest.approx(np.radians(5), abs=1e-3)
    for fmt in ("rosbag1", "mcap", "csv"):
        (path,) = export([trial], tmp_path / fmt, fmt)
        (back,) = read(path)
        assert np.array_equal(back.wrench, trial.wrench)


def test_a_chamfer_guides_a_peg_that_lands_on_it():
    offset = (0.0008, 0.0, 0.0)  # past the 0.25 mm clearance, within a 1 mm chamfer
    plain = simulate(offset, scene=SceneParams(shape_sides=4), protocol=SHORT)
    chamfered = simulate(offset, scene=SceneParams(shape_sides=4, chamfer=0.001), protocol=SHORT)
    assert plain.meta.user["entered_hole"] is False
    assert chamfered.meta.user["entered_hole"] is True
    assert chamfered.meta.user["scene"]["chamfer"] == 0.001


def test_hybrid_replay_of_a_recorded_trial(tmp_path, cli):
    from rerun.chunk import RrdReader

    from ftlog.sim.replay import replay

    recorded = simulate((0.003, 0.0, 0.0), protocol=Protocol(duration=1.5, seed=2))
    again = replay(recorded)
    assert len(again) == len(recorded)
    assert again.meta.user["replay_of"] == recorded.meta.id
    assert steady(again)[2] == pytest.approx(-30.0, abs=1.0)
    assert np.sign(steady(again)[4]) == np.sign(steady(recorded)[4]) == 1  # +x offset: +My, as recorded
    (bag,) = export([recorded], tmp_path / "bag", "rosbag1")
    run = cli("replay", bag, "-o", tmp_path / "replay.rrd")
    assert run.code == 0, run.err
    df = (
        RrdReader(tmp_path / "replay.rrd").stream().collect().reader(index="time", contents="/**").to_pandas()
    )
    assert {
        "/ft/force:Scalars:scalars",
        "/sim/force:Scalars:scalars",
        "/sim/difference/force:Scalars:scalars",
    } <= set(df.columns)
    simulated = np.stack(df["/sim/force:Scalars:scalars"].dropna().to_numpy())
    assert len(simulated) == len(recorded)
    no_pose = recorded.with_columns(Px=np.full(len(recorded), np.nan))
    with pytest.raises(OptionsError, match="no pose"):
        replay(no_pose)


def test_replay_refuses_a_real_pose_that_is_not_relative_to_a_hole(realdata, cli, tmp_path):
    run = cli("replay", realdata / "ros1" / "Test_metal_1.bag", "-o", tmp_path / "replay.rrd")
    assert run.code != 0
    assert "0.241 m from the hole" in run.err
    assert "--hole-pose" in run.err
    assert not (tmp_path / "replay.rrd").exists()


def test_the_yaw_is_the_pegs_angle_to_the_hole_for_every_shape():
    for shape in SHAPES:  # a mesh geom's frame is turned by MuJoCo; the body's is not
        trial = simulate((0.0, 0.0, np.radians(3)), scene=SceneParams(shape_sides=shape),
                         protocol=Protocol(duration=0.3, noise=False))  # fmt: skip
        assert np.degrees(trial["Az"][0]) == pytest.approx(3.0, abs=0.05), shape
