"""The simulated protocol shows the qualitative facts of the real data (short, noise-free trials)."""

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from ftlog.converters import read
from ftlog.errors import OptionsError
from ftlog.export.writers import export
from ftlog.sim import SHAPES, Protocol, SceneParams, simulate
from ftlog.sim.scene import SIMULATOR_1, bed_points, peg_outline
from ftlog.sim.version import SIM_VERSION, UNVERSIONED, mixed
from ftlog.store.dataset import Dataset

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


def test_simulated_trials_carry_the_simulator_version_and_mixing_versions_is_said(tmp_path, cli):
    """An older simulated trial (no version) trained beside a new one: the command says so in one line."""
    trials = [
        simulate((0.003 * (k % 2), 0.0, 0.0), scene=SceneParams(shape_sides=3 + k % 2),
                 protocol=Protocol(duration=1.2, seed=k), trial_id=f"t{k}")
        for k in range(6)
    ]  # fmt: skip
    made = {"version": SIM_VERSION, "mujoco": mujoco.__version__}
    assert all(t.meta.user["simulator"] == made for t in trials)
    assert mixed(t.meta for t in trials) is None
    del trials[0].meta.user["simulator"]  # as a trial simulated before versions were stamped
    warning = mixed(t.meta for t in trials)
    assert warning is not None
    assert f"(5 of version {SIM_VERSION}, 1 {UNVERSIONED} (made before versions were stamped))" in warning
    Dataset.create(tmp_path / "ds").write(trials)
    run = cli("train", tmp_path / "ds", "--task", "shape", "--model", "rndf", "-o", tmp_path / "m.skops",
              "-d", "20", "-l", "0", "-u", "100")  # fmt: skip
    assert run.code == 0, run.err
    (line,) = [line for line in run.err.splitlines() if "simulator versions are mixed" in line]
    assert line.startswith("WARNING: simulated trials of 2 simulator versions are mixed")


@pytest.mark.parametrize("shape", [3, 4, 6])
def test_a_firm_grasp_on_a_compliant_contact_loads_a_diagonal_offset_like_an_on_axis_one(shape):
    """The push spreads over the overlap when the contact, not the grasp, gives: the diagonal's moment
    is then within 2x of the on-axis one at the same distance; with a soft grasp on a stiff contact
    (simulator 1) the peg tilts onto the overlap's inner corners and a diagonal offset barely loads
    the sensor."""

    def size(scene, offset):
        trial = simulate((*offset, 0.0), scene=scene, protocol=Protocol(duration=2.0, noise=False))
        return float(np.hypot(*steady(trial, 50)[3:5]))

    diagonal = (0.003 / np.sqrt(2), 0.003 / np.sqrt(2))
    firm = SceneParams(shape_sides=shape)
    ratio = size(firm, diagonal) / size(firm, (0.003, 0.0))
    assert 0.5 <= ratio <= 2.0
    if shape == 4:
        soft = SceneParams(shape_sides=4, **SIMULATOR_1)
        assert size(soft, diagonal) < 0.15 * size(soft, (0.003, 0.0))


@pytest.mark.parametrize("shape", [3, 4])
def test_a_turn_of_the_peg_shows_in_the_moment_across_the_offset(shape):
    """At +3 mm on x the overlap is a strip along the hole's +x edge; a turn makes it a trapezoid whose
    centroid moves along y, so Mx changes with the turn by more than the FT-150's resolution
    (0.02 N·m), the other way round at -3 mm (there the strip is on the -x edge). Without the bed
    (the face's contact at the overlap's corners only) the change is much smaller."""

    def turn(scene, x):
        def mx(degrees):
            trial = simulate((x, 0.0, np.radians(degrees)), scene=scene,
                             protocol=Protocol(duration=2.0, noise=False))  # fmt: skip
            return float(steady(trial, 50)[3])

        return mx(3) - mx(-3)

    scene = SceneParams(shape_sides=shape)
    right, left = turn(scene, 0.003), turn(scene, -0.003)
    assert min(abs(right), abs(left)) > 0.02
    assert np.sign(right) == -np.sign(left)
    assert abs(turn(replace(scene, bed_pitch=0.0), 0.003)) < 0.5 * abs(right)


@pytest.mark.parametrize("shape", [3, 4, 6])
def test_the_bed_of_spheres_covers_the_pegs_face(shape):
    """Every point of the face is within a pitch of a sphere, and no sphere reaches past the face's edge."""
    scene = SceneParams(shape_sides=shape, bed_pitch=0.0015)
    assert not bed_points(replace(scene, shape_sides=200))  # the round peg's cylinder has none
    centres = np.array(bed_points(scene))
    outline = np.array(peg_outline(scene))
    rng = np.random.default_rng(0)
    reach = np.abs(outline).max()
    probes = rng.uniform(-reach, reach, size=(4000, 2))
    edges = np.roll(outline, -1, axis=0) - outline
    inside = np.all(
        edges[:, 0] * (probes[:, None, 1] - outline[:, 1])
        - edges[:, 1] * (probes[:, None, 0] - outline[:, 0])
        >= 0,
        axis=1,
    )
    nearest = np.min(np.linalg.norm(probes[inside][:, None] - centres[None], axis=2), axis=1)
    assert nearest.max() <= scene.bed_pitch + scene.bed_radius
    radius = np.linalg.norm(centres, axis=1).max() + scene.bed_radius
    assert radius <= np.linalg.norm(outline, axis=1).max() + 1e-9
    trial = simulate((0.003, 0.0, 0.0), scene=scene, protocol=Protocol(duration=1.0, noise=False))
    assert trial.meta.user["true_contact_time"] is not None  # the spheres touch: contact is seen
    assert abs(steady(trial, 20)[2] + 30) < 1.5


def test_a_placement_error_moves_the_peg_but_not_its_recorded_pose():
    """The robot records where it meant the peg to be; the F/T is of where the peg really stands."""
    offset = (0.003, 0.0, 0.0)
    exact = simulate(offset, scene=SceneParams(shape_sides=4), protocol=Protocol(duration=1.0, noise=False))
    spread = Protocol(duration=1.0, noise=False, position_error=0.001, seed=3)
    ex, ey = spread.error()
    assert spread.error() == (ex, ey)
    assert max(abs(ex), abs(ey)) > 1e-4
    assert replace(spread, seed=4).error() != (ex, ey)
    with pytest.raises(OptionsError, match="position_error"):  # a spread past the hole's block
        Protocol(position_error=0.05)
    off = simulate(offset, scene=SceneParams(shape_sides=4), protocol=spread)
    assert off.meta.user["position_error"] == [ex, ey]
    for trial in (exact, off):  # the pose is the commanded one, before contact moves anything
        assert abs(trial["Px"][0] - 0.003) < 2e-5
        assert abs(trial["Py"][0]) < 2e-5
    # The moment follows the true offset: My ~ Fz x, so it changes by the error on x.
    my_exact, my_off = steady(exact, 20)[4], steady(off, 20)[4]
    assert abs(my_off - my_exact) > 0.3 * abs(30 * ex)


@pytest.mark.parametrize("rate", [100.0, 125.0, 1000.0])
def test_the_samples_are_at_the_protocols_rate_whatever_the_scenes_step(rate):
    """A rate the 2.5 ms step does not divide (1 kHz: a replayed recording's) takes a finer step."""
    trial = simulate((0.003, 0.0, 0.0), scene=SceneParams(shape_sides=4),
                     protocol=Protocol(duration=0.2, rate=rate, noise=False))  # fmt: skip
    assert np.allclose(np.diff(trial["t"]), 1.0 / rate)
    assert trial.meta.sample_rate == rate
    step = trial.meta.user["scene"]["timestep"]
    assert step <= 0.0025
    assert math.isclose(round(1.0 / (rate * step)), 1.0 / (rate * step))


def test_an_unstable_simulation_is_an_error_not_a_recording(tmp_path, cli, monkeypatch):
    """A grasp too stiff for the step blows up; MuJoCo resets and goes on, so ftlog must stop it.

    Before: `ftlog simulate --grasp-stiffness 10000` wrote forces of 6e7 N with exit 0.
    """
    from ftlog.sim.protocol import SimulationError, _checked

    monkeypatch.chdir(tmp_path)  # MuJoCo's own log would land here
    stiff = SceneParams(shape_sides=4, grasp_stiffness=1e4)
    with pytest.raises(SimulationError, match=r"Fx = -?\d+ N at t = 0\.\d+ s, beyond the FT-150's ±150 N"):
        simulate((0.003, 0.0, 0.0), scene=stiff, protocol=SHORT)
    data = mujoco.MjData(mujoco.MjModel.from_xml_string("<mujoco/>"))
    assert _checked(data, np.ones(6), 0.5, []) is not None  # in range, no warning: the reading
    data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 1  # what MuJoCo counts before it resets
    assert _checked(data, np.ones(6), 0.5, []) is not None  # a sample looks at what the handler said
    with pytest.raises(SimulationError, match=r"unstable at t = 0\.500 s \(huge QACC\).*--grasp-stiffness"):
        _checked(data, np.ones(6), 0.5, ["huge QACC. Time = 0.8."])
    with pytest.raises(SimulationError, match=r"unstable at t = 1\.000 s \(MuJoCo counted a warning\)"):
        _checked(data, np.ones(6), 1.0, [], last=True)  # the last check reads the counters
    with pytest.raises(SimulationError, match=r"\(a reading of NaN\)"):
        _checked(mujoco.MjData(data.model), np.full(6, np.nan), 1.0, [])
    run = cli("simulate", "-o", tmp_path / "out", "--shape", "4", "--offset", "3,0", "--duration", "1.5",
              "--grasp-stiffness", "10000")  # fmt: skip
    assert run.code == 1
    (line,) = run.err.strip().splitlines()
    assert line.startswith("ftlog: error: the simulated sensor read Fx")
    assert not (tmp_path / "out").exists()
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    run = cli("simulate", "-o", tmp_path / "out", "--grasp-stiffness", "0")
    assert run.code == 2
    assert "--grasp-stiffness" in run.err


def test_the_pegs_seat_in_the_gripper_tilts_it_per_pick():
    """--grasp-tilt: a seeded tilt per pick, recorded, that moves the moment as a tilted face does."""
    tilted = Protocol(duration=1.5, noise=False, grasp_tilt=np.radians(0.05), seed=4)
    assert tilted.seat() != replace(tilted, seed=5).seat()  # a pick per trial by default
    assert replace(tilted, grasp_seed=9).seat() == replace(tilted, seed=5, grasp_seed=9).seat()  # one pick
    assert Protocol().seat() == (0.0, 0.0)
    flat = simulate((0.003, 0.0, 0.0), protocol=replace(tilted, grasp_tilt=0.0))
    trial = simulate((0.003, 0.0, 0.0), protocol=tilted)
    assert trial.meta.user["grasp_tilt"] == list(tilted.seat())
    assert flat.meta.user["grasp_tilt"] == [0.0, 0.0]
    assert np.abs(steady(trial)[3:5] - steady(flat)[3:5]).max() > 0.01  # hundredths of a degree show
    with pytest.raises(OptionsError, match="grasp_tilt must be within"):
        Protocol(grasp_tilt=np.radians(2))
