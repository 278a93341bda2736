"""The peg-in-hole scene built in code as MJCF: an n-gon peg on a compliant grasp, a hole of convex walls."""

from __future__ import annotations

import math

from ftlog.core.geometry import (
    FT_HEIGHT,
    FT_THICKNESS,
    ROUND,
    ROUND_FROM,
    ROUND_WALLS,
    SHAPES,
    SIMULATOR_1,
    Box,
    SceneParams,
    peg_bottom,
    peg_outline,
    wall_boxes,
)


def _peg_geom(params: SceneParams) -> tuple[str, str]:
    """Return (asset, geom) MJCF for the peg, its bottom face at z = -peg_height below its body."""
    half = params.peg_height / 2
    common = f'name="peg" pos="0 0 {-half:.6f}" mass="0.05" rgba=".85 .35 .2 1"'
    if params.round:
        return "", f'<geom type="cylinder" size="{params.size / 2:.6f} {half:.6f}" {common}/>'
    corners = peg_outline(params)
    vertex = " ".join(f"{x:.7f} {y:.7f} {z:.7f}" for z in (-half, half) for x, y in corners)
    return f'<mesh name="peg" vertex="{vertex}"/>', f'<geom type="mesh" mesh="peg" {common}/>' + _bed(params)


def bed_points(params: SceneParams) -> list[tuple[float, float]]:
    """Return the centres (x, y in m) of the bed's spheres: a grid inside the face, and its edges.

    The round peg has none: its cylinder's contact already spreads over the face, and a turn of
    it changes nothing.
    """
    if params.bed_pitch <= 0 or params.round:
        return []
    pitch, inset = params.bed_pitch, params.bed_radius
    outline = peg_outline(params)
    n = len(outline)
    shrink = 1 - inset / (params.size / 2)  # corners inset toward the centre
    corners = [(x * shrink, y * shrink) for x, y in outline]
    edge = []
    for k in range(n):
        (x1, y1), (x2, y2) = corners[k], corners[(k + 1) % n]
        steps = max(1, math.ceil(math.hypot(x2 - x1, y2 - y1) / pitch))
        edge += [(x1 + (x2 - x1) * j / steps, y1 + (y2 - y1) * j / steps) for j in range(steps)]

    def inside(x: float, y: float) -> bool:
        for k in range(n):
            (x1, y1), (x2, y2) = corners[k], corners[(k + 1) % n]
            if ((x2 - x1) * (y - y1) - (y2 - y1) * (x - x1)) / math.hypot(x2 - x1, y2 - y1) < pitch / 2:
                return False
        return True

    reach = params.size / 2 / math.cos(math.pi / n)
    count = math.floor(reach / pitch)
    grid = [(i * pitch, j * pitch) for i in range(-count, count + 1) for j in range(-count, count + 1)]
    return edge + [(x, y) for x, y in grid if inside(x, y)]


def _bed(params: SceneParams) -> str:
    """Return the MJCF of the bed's spheres (massless, on the peg's body)."""
    z = -params.peg_height - params.bed_drop + params.bed_radius
    return "".join(
        f'<geom type="sphere" size="{params.bed_radius:.6f}" pos="{x:.6f} {y:.6f} {z:.6f}" mass="0" '
        'rgba=".85 .35 .2 1"/>'
        for x, y in bed_points(params)
    )


def _geom(box: Box) -> str:
    return (
        f'<geom type="box" size="{" ".join(f"{v:.6f}" for v in box.half_size)}" '
        f'pos="{" ".join(f"{v:.6f}" for v in box.center)}" quat="{" ".join(f"{v:.7f}" for v in box.quat)}" '
        'rgba=".55 .6 .65 1"/>'
    )


def build_xml(params: SceneParams, seat: tuple[float, float] = (0.0, 0.0)) -> str:
    """Return the MJCF of the scene: hole at the origin (plate top z = 0), peg above it on the drive chain.

    `seat` is how this pick's peg sits in the gripper: its rest tilt about x and y (rad).
    """
    asset, peg = _peg_geom(params)
    hinge = f'stiffness="{params.grasp_stiffness}" damping="{params.grasp_damping}"' + (
        f' armature="{params.grasp_armature}"' if params.grasp_armature else ""
    )
    noslip = f' noslip_iterations="{params.noslip}"' if params.noslip else ""
    return f"""<mujoco model="ftlog peg-in-hole">
  <compiler angle="radian"/>
  <option timestep="{params.timestep}" integrator="implicitfast" cone="elliptic"{noslip}/>
  <default>
    <geom condim="4" friction="{params.friction} 0.005 0.0001" solref="{params.contact_timeconst} 1" solimp="0.95 0.99 0.001"/>
  </default>
  <asset>{asset}</asset>
  <worldbody>
    <body name="hole">
      {"".join(_geom(box) for box in wall_boxes(params))}
    </body>
    <body name="carriage">
      <joint name="x" type="slide" axis="1 0 0" damping="50"/>
      <joint name="y" type="slide" axis="0 1 0" damping="50"/>
      <joint name="z" type="slide" axis="0 0 1" damping="50"/>
      <joint name="yaw" type="hinge" axis="0 0 1" damping="1"/>
      <geom type="box" size="0.01 0.01 0.01" pos="0 0 {FT_HEIGHT + 0.02}" mass="1" contype="0" conaffinity="0"/>
      <body name="ft" pos="0 0 {FT_HEIGHT}">
        <site name="ft_sensor" pos="0 0 0"/>
        <geom type="cylinder" size="0.02 {FT_THICKNESS}" mass="0.3" contype="0" conaffinity="0"/>
        <body name="peg_body" pos="0 0 {-FT_THICKNESS}">
          <joint name="grasp_x" type="hinge" axis="1 0 0" springref="{seat[0]:.9f}" {hinge}/>
          <joint name="grasp_y" type="hinge" axis="0 1 0" springref="{seat[1]:.9f}" {hinge}/>
          {peg}
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position joint="x" kp="20000" kv="400"/>
    <position joint="y" kp="20000" kv="400"/>
    <position joint="z" kp="20000" kv="400"/>
    <position joint="yaw" kp="200" kv="4"/>
  </actuator>
  <sensor>
    <force site="ft_sensor"/>
    <torque site="ft_sensor"/>
  </sensor>
</mujoco>"""


__all__ = [
    "FT_HEIGHT",
    "FT_THICKNESS",
    "ROUND",
    "ROUND_FROM",
    "ROUND_WALLS",
    "SHAPES",
    "SIMULATOR_1",
    "Box",
    "SceneParams",
    "bed_points",
    "build_xml",
    "peg_bottom",
    "peg_outline",
    "wall_boxes",
]
