"""The peg and the hole in numbers: shapes, sizes, the hole's walls as boxes, the peg's outline (m)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from ftlog.errors import OptionsError

ROUND = 200  # the paper's round peg: n = 200
ROUND_WALLS = (
    24  # the round hole in convex pieces: a 200-gon mesh is slow and unsteady, 24 runs 15 % faster than 32
)
ROUND_FROM = 32  # a peg with this many sides or more is simulated as a cylinder
SHAPES = (3, 4, 5, 6, ROUND)
# What simulator 1's scene had where simulator 2's differs (for comparisons: replace(scene, **SIMULATOR_1)).
SIMULATOR_1 = {
    "contact_timeconst": 0.002,
    "grasp_stiffness": 20.0,
    "grasp_armature": 0.0,
    "bed_pitch": 0.0,
    "timestep": 0.001,
}
# Heights of the drive chain: carriage origin -> F/T body -> peg top.
FT_HEIGHT = 0.06
FT_THICKNESS = 0.005


@dataclass(frozen=True)
class SceneParams:
    """Everything that shapes the scene, in SI units.

    `size` is the peg's width across flats (the diameter for the round peg); `clearance` is
    the hole's extra width across flats. `friction` is the sliding friction of PLA on PLA;
    `grasp_stiffness` (N·m/rad) and `grasp_damping` of the two hinges between the F/T body and
    the peg set how much the peg tilts at contact (`grasp_armature`, kg·m², the hinges' added
    inertia, keeps a stiff grasp stable at the `timestep`); `contact_timeconst` (s) is MuJoCo's
    contact stiffness (larger: softer). A firm grasp on a compliant contact, as a gripper on a
    UR5 pressing printed PLA, spreads the push over the face's overlap with the hole's top, so
    that a diagonal offset loads the sensor as an on-axis one does (simulator 2; simulator 1 had
    20 N·m/rad on 0.002 s, on which the peg tilted onto the overlap's inner corners). The face
    touches through a bed of spheres (`bed_pitch` apart, `bed_radius`, hanging `bed_drop` below
    it) that resolves the overlap's area, where MuJoCo's convex contact puts a force at its
    corners only: with it a turn of the peg shows in Mx and My (the round peg has none).
    `chamfer` cuts the hole's top edges at 45 degrees (m), which guides a peg that lands within
    it into the hole; `noslip` adds MuJoCo's no-slip iterations, which stop the slow creep of a
    peg resting on an edge (steadier steady phase, slower steps).
    """

    shape_sides: int = 4
    size: float = 0.02
    clearance: float = 0.0005
    depth: float = 0.02
    wall: float = 0.02
    peg_height: float = 0.04
    friction: float = 0.3
    grasp_stiffness: float = 3000.0
    grasp_damping: float = 0.2
    grasp_armature: float = 0.01
    contact_timeconst: float = 0.02
    bed_pitch: float = 0.0015
    bed_radius: float = 0.0005
    bed_drop: float = 0.0002
    chamfer: float = 0.0
    noslip: int = 0
    timestep: float = 0.0025

    def __post_init__(self) -> None:
        if self.shape_sides < 3:
            raise OptionsError(f"shape_sides must be >= 3 (200 for the round peg), got {self.shape_sides}")
        for name in ("size", "depth", "wall", "peg_height", "timestep", "contact_timeconst", "bed_radius"):
            if not getattr(self, name) > 0:
                raise OptionsError(f"scene {name} must be > 0, got {getattr(self, name)}")
        if (
            min(self.clearance, self.friction, self.chamfer, self.grasp_armature) < 0
            or self.grasp_stiffness <= 0
        ):
            raise OptionsError(
                "clearance, chamfer, friction and grasp_armature must be >= 0, grasp_stiffness > 0"
            )

    @property
    def round(self) -> bool:
        """Return True for the round peg (a cylinder): ROUND_FROM sides or more."""
        return self.shape_sides >= ROUND_FROM

    def to_dict(self) -> dict[str, Any]:
        """Return the parameters as plain data, for metadata."""
        return asdict(self)


@dataclass(frozen=True)
class Box:
    """A box of the hole's walls: centre (m), half sizes (m) and orientation (w, x, y, z)."""

    center: tuple[float, float, float]
    half_size: tuple[float, float, float]
    quat: tuple[float, float, float, float]


def _quat(angle: float, tilt: float = 0.0) -> tuple[float, float, float, float]:
    """Return the quaternion (w, x, y, z) of a turn `angle` about z, then `tilt` about the new y axis."""
    cz, sz = math.cos(angle / 2), math.sin(angle / 2)
    cy, sy = math.cos(tilt / 2), math.sin(tilt / 2)
    return (cz * cy, -sz * sy, cz * sy, sz * cy)


def _box(angle: float, radial: tuple[float, float], height: tuple[float, float], half_length: float) -> Box:
    """Return a box spanning `radial` (distance from the hole axis) and `height` (z), turned by `angle`."""
    (inner, outer), (bottom, top) = radial, height
    middle = (inner + outer) / 2
    center = (middle * math.cos(angle), middle * math.sin(angle), (top + bottom) / 2)
    return Box(center, ((outer - inner) / 2, half_length, (top - bottom) / 2), _quat(angle))


def wall_boxes(params: SceneParams) -> list[Box]:
    """Return the convex pieces of the hole's walls, outside the hole polygon, tops at z = 0.

    One box per edge; with a chamfer of size c, the edge's top is cut at 45 degrees: a low box,
    a high box set back by c, and a box turned 45 degrees whose face is the chamfer.
    """
    n = ROUND_WALLS if params.round else params.shape_sides
    apothem = (params.size + params.clearance) / 2  # for the round hole: the polygon around its circle
    half_length = apothem * math.tan(math.pi / n) + params.wall * math.tan(math.pi / n) + 0.002
    outer, c = apothem + params.wall, min(params.chamfer, params.depth / 2, params.wall / 2)
    boxes = []
    for k in range(n):
        angle = 2 * math.pi * k / n
        if c <= 0:
            boxes.append(_box(angle, (apothem, outer), (-params.depth, 0.0), half_length))
            continue
        boxes.append(_box(angle, (apothem, outer), (-params.depth, -c), half_length))
        boxes.append(_box(angle, (apothem + c, outer), (-c, 0.0), half_length))
        corner = (
            apothem + c
        )  # the diamond's centre: its inner-upper face runs from (apothem, -c) to (apothem + c, 0)
        half = c / math.sqrt(2)
        center = (corner * math.cos(angle), corner * math.sin(angle), -c)
        boxes.append(Box(center, (half, half_length, half), _quat(angle, math.pi / 4)))
    reach = params.size / 2 + params.clearance + params.wall
    boxes.append(Box((0.0, 0.0, -params.depth - 0.005), (reach, reach, 0.005), (1.0, 0.0, 0.0, 0.0)))
    return boxes


def peg_outline(params: SceneParams) -> list[tuple[float, float]]:
    """Return the corners of the peg's n-gon (x, y in m); the round peg as a 48-gon."""
    n = 48 if params.round else params.shape_sides
    radius = params.size / 2 if params.round else params.size / 2 / math.cos(math.pi / n)
    offset = 0.0 if params.round else math.pi / n
    return [(radius * math.cos(2 * math.pi * k / n + offset), radius * math.sin(2 * math.pi * k / n + offset))
            for k in range(n)]  # fmt: skip


def peg_bottom(params: SceneParams) -> float:
    """Return the height of the peg's bottom face above the carriage origin (negative: below it)."""
    return FT_HEIGHT - FT_THICKNESS - params.peg_height
