"""The paper's protocol in MuJoCo: settle, tare, approach at an offset, push with 30 N, record at 100 Hz."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from ftlog.core.schema import Counts, Offset, Source, Trial, TrialMeta
from ftlog.errors import OptionsError, SimulationError
from ftlog.sim.scene import SceneParams, build_xml, peg_bottom
from ftlog.sim.synthetic import START_NS, ft150
from ftlog.sim.version import SIM_VERSION, SIMULATED, stamp

Array = np.ndarray[Any, Any]
MAX_POSITION_ERROR = 0.005  # m: a larger spread puts pegs off the hole's block, the pose meaningless
MAX_GRASP_TILT = math.radians(1.0)  # rad: a larger spread lands every face on an edge
CHANNELS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
SENSOR_RANGE = np.array([150.0, 150.0, 150.0, 15.0, 15.0, 15.0])  # the FT-150's range, N and N·m


@dataclass(frozen=True)
class Protocol:
    """How a trial is run: the push, its timing, the recording and the sensor model.

    The carriage holds still for `settle` s, the sensor is tared (a tare during free fall reads
    the wrong weight), then an admittance law in z drives the peg down until it pushes with
    `push` N: the z set point moves at (-push - Fz) / `damping` m/s. Samples are taken at
    `rate` Hz for `duration` s after the tare, in the FT-150's frame and sign convention
    (pushing down reads Fz = -push), with its noise and resolution unless `noise` is False.
    `position_error` (m) is the spread of where the robot really puts the peg (the UR5's
    repeatability, the peg's seat in the gripper): each trial's peg stands off its commanded
    offset by a normal draw of that standard deviation per axis (seeded), and the recorded pose
    is the commanded one, as the robot's own pose is. `grasp_tilt` (rad) is the spread of how
    the peg sits in the gripper after a pick: its face rests tilted about x and y by a normal
    draw of that standard deviation, seeded by `grasp_seed` (one pick) or by `seed` when it is
    None (a pick per trial, as the paper's protocol picks the peg for each trial).
    `turn_damping` (N·m·s/rad) > 0 puts the wrist's yaw under admittance too, as a T2 action's
    moment command is: the yaw set point turns at -Mz / turn_damping rad/s, so the peg yields to
    the torque the hole's edges put on a turned peg; 0 (the grid's trials) holds the yaw still.
    """

    push: float = 30.0
    duration: float = 10.0
    rate: float = 100.0
    settle: float = 0.3
    start_height: float = 0.003
    damping: float = 1500.0
    noise: bool = True
    seed: int = 0
    position_error: float = 0.0
    grasp_tilt: float = 0.0
    grasp_seed: int | None = None
    turn_damping: float = 0.0

    def __post_init__(self) -> None:
        if not (self.rate > 0 and self.duration > 0 and 0 <= self.position_error <= MAX_POSITION_ERROR):
            raise OptionsError(
                f"protocol rate and duration must be > 0 and position_error within 0..{MAX_POSITION_ERROR} m "
                f"(past it the peg misses the hole's block), got rate={self.rate}, "
                f"duration={self.duration}, position_error={self.position_error}"
            )
        if not (math.isfinite(self.turn_damping) and self.turn_damping >= 0):
            raise OptionsError(f"protocol turn_damping must be >= 0 (0: yaw held), got {self.turn_damping}")
        if not 0 <= self.grasp_tilt <= MAX_GRASP_TILT:
            raise OptionsError(
                f"protocol grasp_tilt must be within 0..{MAX_GRASP_TILT:.4f} rad (1 degree; past it every "
                f"face lands on an edge), got {self.grasp_tilt}"
            )

    def seat(self) -> tuple[float, float]:
        """Return this pick's tilt of the peg in the gripper about x and y, rad: a seeded normal draw."""
        return _pair(self.grasp_tilt, self.seed if self.grasp_seed is None else self.grasp_seed, 23)

    def error(self) -> tuple[float, float]:
        """Return this trial's (x, y) placement error, m: a seeded normal draw, 0 without a spread."""
        return _pair(self.position_error, self.seed, 17)

    def to_dict(self) -> dict[str, Any]:
        """Return the protocol as plain data, for metadata."""
        return asdict(self)


def _pair(spread: float, seed: int, stream: int) -> tuple[float, float]:
    """Return two normal draws of sd `spread` from the seed's own stream (0, 0 without a spread)."""
    if spread <= 0:
        return 0.0, 0.0
    a, b = np.random.default_rng([seed, stream]).normal(0.0, spread, 2)
    return float(a), float(b)


@dataclass
class _Record:
    t: list[float] = field(default_factory=list)
    wrench: list[Array] = field(default_factory=list)
    pose: list[Array] = field(default_factory=list)
    error: tuple[float, float] = (0.0, 0.0)  # the peg's placement error, m
    seat: tuple[float, float] = (0.0, 0.0)  # the peg's tilt in the gripper, rad


def simulate(
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
    *,
    scene: SceneParams | None = None,
    protocol: Protocol | None = None,
    trial_id: str | None = None,
    follow: Callable[[float], tuple[float, float, float]] | None = None,
) -> Trial:
    """Run one trial: the peg `offset` (x m, y m, angle rad) from the hole; return it with ground truth.

    With `follow`, the x, y and yaw set points follow `follow(t)` after the tare (a replay of a
    recorded pose); z is always the admittance push.
    """
    protocol = protocol or Protocol()
    if follow is not None and protocol.turn_damping:
        raise OptionsError("a replay's yaw follows the recorded pose: turn_damping is for a push without one")
    scene = _stepped(scene or SceneParams(), protocol.rate)
    seat = protocol.seat()
    model = mujoco.MjModel.from_xml_string(build_xml(scene, seat))
    data = mujoco.MjData(model)
    x, y, angle = (float(v) for v in offset)
    ex, ey = protocol.error()
    z0 = protocol.start_height - peg_bottom(scene)
    data.qpos[:6] = [x + ex, y + ey, z0, angle, *seat]  # the carriage, then the peg's seat in the grasp
    data.ctrl[:] = [x + ex, y + ey, z0, angle]
    mujoco.mj_forward(model, data)
    peg_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "peg")
    peg_body = int(model.geom_bodyid[peg_geom])
    dt = model.opt.timestep
    every = max(1, round(1.0 / (protocol.rate * dt)))
    settle_steps = round(protocol.settle / dt)
    steps = settle_steps + round(protocol.duration / dt)
    tare = np.zeros(6)
    z_set, yaw_set = z0, angle
    record = _Record(error=(ex, ey), seat=seat)
    contact_time: float | None = None
    with _warnings_kept() as said:
        for step in range(steps):
            if step == settle_steps:
                tare = data.sensordata[:6].copy()
            if step >= settle_steps:
                fz = data.sensordata[2] - tare[2]
                z_set += dt * (-protocol.push - fz) / protocol.damping
                data.ctrl[2] = z_set
                if follow is not None:
                    fx, fy, data.ctrl[3] = follow((step - settle_steps) * dt)
                    data.ctrl[0], data.ctrl[1] = fx + ex, fy + ey
                elif protocol.turn_damping:
                    yaw_set -= dt * (data.sensordata[5] - tare[5]) / protocol.turn_damping
                    data.ctrl[3] = yaw_set
                if (step - settle_steps) % every == 0:
                    record.t.append((step - settle_steps) * dt)
                    record.wrench.append(_checked(data, data.sensordata[:6] - tare, record.t[-1], said))
                    record.pose.append(_pose(data, peg_geom, peg_body, scene) - (ex, ey, 0.0, 0.0))
            mujoco.mj_step(model, data)
            if contact_time is None and step >= settle_steps and _touching(model, data, peg_body):
                contact_time = (step + 1 - settle_steps) * dt
        _checked(data, np.zeros(6), steps * dt - protocol.settle, said, last=True)
    return _trial(record, contact_time, scene, protocol, (x, y, angle), trial_id)


@contextmanager
def _warnings_kept() -> Iterator[list[str]]:
    """Collect MuJoCo's warnings: unhandled, it prints them and writes MUJOCO_LOG.TXT where the user is."""
    said: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)
    try:
        yield said
    finally:
        mujoco.set_mju_user_warning(previous)


def _checked(data: mujoco.MjData, reading: Array, t: float, said: list[str], *, last: bool = False) -> Array:
    """Return the reading; raise when MuJoCo warned (it resets and goes on) or it is beyond the FT-150.

    MuJoCo calls the warning handler `said` collects from at a warning's first occurrence, so
    each sample looks at that list only; the `last` check reads every warning's counter too.
    """
    counted = last and any(w.number for w in data.warning)
    if said or counted or not np.isfinite(reading).all():
        why = "MuJoCo counted a warning" if counted else "a reading of NaN"
        why = said[0].split(". ")[0] if said else why  # its own words, without its Time
        raise SimulationError(f"the simulation went unstable at t = {t:.3f} s ({why}): {_too_stiff(data)}")
    beyond = np.abs(reading) > SENSOR_RANGE
    if beyond.any():
        k = int(np.argmax(beyond))
        unit = "N" if k < 3 else "N·m"
        raise SimulationError(
            f"the simulated sensor read {CHANNELS[k]} = {reading[k]:.4g} {unit} at t = {t:.3f} s, beyond "
            f"the FT-150's ±{SENSOR_RANGE[k]:g} {unit}: {_too_stiff(data)}"
        )
    return reading


def _too_stiff(data: mujoco.MjData) -> str:
    """Return what to do about a simulation that blew up (built only when one has)."""
    return (
        f"the scene is too stiff for its {data.model.opt.timestep * 1e3:g} ms step; lower the grasp "
        f"stiffness (ftlog simulate --grasp-stiffness, {SceneParams.grasp_stiffness:g} N·m/rad by default)"
    )


def _stepped(scene: SceneParams, rate: float) -> SceneParams:
    """Return the scene with a step that divides the sampling period (1 kHz needs 1 ms, not 2.5)."""
    per_sample = math.ceil(1.0 / (rate * scene.timestep) - 1e-9)
    step = 1.0 / (rate * per_sample)
    return scene if math.isclose(step, scene.timestep) else replace(scene, timestep=step)


def trial_name(shape_sides: int, x: float, y: float, angle: float, seed: int) -> str:
    """Return the id of a simulated trial: shape, offset in mm, angle in degrees and seed."""
    return f"sim-n{shape_sides}-x{x * 1e3:+.1f}-y{y * 1e3:+.1f}-a{np.degrees(angle):+.0f}-s{seed}"


def _touching(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> bool:
    """Return True when any geom of the peg's body (its mesh, its bed's spheres) touches something."""
    bodies = model.geom_bodyid
    return any(
        body in (bodies[data.contact[i].geom1], bodies[data.contact[i].geom2]) for i in range(data.ncon)
    )


def _pose(data: mujoco.MjData, peg: int, body: int, scene: SceneParams) -> Array:
    """Return Px Py Pz Az of the peg relative to the hole: its bottom centre and its yaw.

    The orientation is the peg body's: MuJoCo turns a mesh geom's frame to the mesh's principal
    axes, which for a symmetric n-gon is an arbitrary turn (90 degrees for n = 3, 5, 6).
    """
    centre = data.geom_xpos[peg]
    rotation = data.xmat[body].reshape(3, 3)
    bottom = centre - rotation[:, 2] * scene.peg_height / 2
    yaw = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
    return np.array([bottom[0], bottom[1], bottom[2], yaw])


def _settling(t: Array, fz: Array, push: float, after: float | None) -> float | None:
    """Return the first time after contact from which Fz stays within 1 N of -push to the end."""
    if after is None:
        return None
    outside = np.flatnonzero((np.abs(fz + push) > 1.0) | (t < after))
    if len(outside) == len(t):
        return None
    last = int(outside[-1]) + 1 if len(outside) else 0
    return float(t[last]) if last < len(t) else None


def _trial(
    record: _Record,
    contact_time: float | None,
    scene: SceneParams,
    protocol: Protocol,
    offset: tuple[float, float, float],
    trial_id: str | None,
) -> Trial:
    t = np.array(record.t)
    clean = np.array(record.wrench)
    pose = np.array(record.pose)
    wrench = ft150(clean, np.random.default_rng(protocol.seed)) if protocol.noise else clean
    n = len(t)
    settling = _settling(t, clean[:, 2], protocol.push, contact_time)
    entered = bool(pose[-1, 2] < -scene.depth / 2)
    columns = {
        "t": t,
        "cont": np.arange(n, dtype=np.int64),
        "stamp_ns": START_NS + protocol.seed * 60_000_000_000 + np.round(t * 1e9).astype(np.int64),
        **{
            name: np.ascontiguousarray(wrench[:, i])
            for i, name in enumerate(("Fx", "Fy", "Fz", "Mx", "My", "Mz"))
        },
        **{name: np.ascontiguousarray(pose[:, i]) for i, name in enumerate(("Px", "Py", "Pz", "Az"))},
    }
    x, y, angle = offset
    name = trial_id or trial_name(scene.shape_sides, x, y, angle, protocol.seed)
    made = f"MuJoCo {mujoco.__version__} simulation of the paper's protocol (simulator {SIM_VERSION})"
    meta = TrialMeta(
        id=name,
        shape_sides=scene.shape_sides,
        offset=Offset(x, y, angle),
        clearance=scene.clearance,
        sensor_frame="ft_sensor",
        sample_rate=protocol.rate,
        source=Source(
            format=SIMULATED,
            notes=[made],
        ),
        counts=Counts(read={"simulation": n}, written=n),
        user={
            "synthetic": True,
            "simulator": stamp(mujoco.__version__),
            "true_contact_time": contact_time,
            "true_settling_time": settling,
            "entered_hole": entered,
            "position_error": list(record.error),
            "grasp_tilt": list(record.seat),
            "scene": scene.to_dict(),
            "protocol": protocol.to_dict(),
        },
    )
    return Trial(columns, meta)
