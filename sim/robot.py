"""The mobile robot: a planar base, a mast and four 90 degree cameras, as MJCF."""

from __future__ import annotations

import math
from dataclasses import dataclass

from clipnav.sim.errors import ConfigError

CAMERA_NAMES: tuple[str, ...] = ("front", "left", "back", "right")
"""Camera order everywhere in clipnav; yaw offsets 0, +90, 180, 270 degrees from the base."""

CAMERA_YAW_OFFSETS: tuple[float, ...] = (0.0, math.pi / 2.0, math.pi, 3.0 * math.pi / 2.0)

BASE_RADIUS = 0.2
"""Radius of the base cylinder, metres."""
BASE_BOTTOM = 0.05
"""Height of the base's underside above the floor, metres (rugs and thresholds pass under)."""
BASE_TOP = 0.35
MAST_RADIUS = 0.03


@dataclass(frozen=True)
class RobotConfig:
    """Robot geometry and sensors.

    camera_height: height of the camera centres above the floor, metres.
    width, height: image size of each camera, pixels; horizontal field of view is 90 deg.
    depth, segmentation: also render depth (metres) / segmentation (geom ids) per camera.
    max_speed: forward speed limit, m/s. max_yaw_rate: rad/s.
    """

    camera_height: float = 1.3
    width: int = 224
    height: int = 224
    depth: bool = False
    segmentation: bool = False
    max_speed: float = 0.6
    max_yaw_rate: float = 1.5

    def __post_init__(self) -> None:
        if not 0.4 <= self.camera_height <= 2.2:
            raise ConfigError(f"camera_height must be in [0.4, 2.2] m, got {self.camera_height}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if not isinstance(value, int) or not 16 <= value <= 2048:
                raise ConfigError(f"{name} must be an int in [16, 2048] pixels, got {value!r}")
        if self.max_speed <= 0 or self.max_yaw_rate <= 0:
            raise ConfigError("max_speed and max_yaw_rate must be positive")

    @property
    def fovy_degrees(self) -> float:
        """Vertical field of view that gives 90 deg horizontally at this aspect ratio."""
        return math.degrees(
            2.0 * math.atan(math.tan(math.radians(45.0)) * self.height / self.width)
        )


def camera_xyaxes(yaw_offset: float) -> str:
    """MJCF ``xyaxes`` of a camera looking along ``yaw_offset`` in the base frame.

    MuJoCo cameras look down their -z axis with +y up; x is the image's right.
    """
    c, s = math.cos(yaw_offset), math.sin(yaw_offset)
    return f"{s:.6f} {-c:.6f} 0 0 0 1"


def robot_xml(config: RobotConfig = RobotConfig()) -> str:
    """A complete ``<mujoco>`` document with the robot, to be included by ``scene.xml``."""
    mast_half = (config.camera_height - BASE_TOP) / 2.0
    cams = "\n".join(
        f'      <camera name="robot/cam_{name}" pos="0 0 {config.camera_height:.4f}" '
        f'xyaxes="{camera_xyaxes(offset)}" fovy="{config.fovy_degrees:.6f}" '
        f'resolution="{config.width} {config.height}"/>'
        for name, offset in zip(CAMERA_NAMES, CAMERA_YAW_OFFSETS, strict=True)
    )
    base_half = (BASE_TOP - BASE_BOTTOM) / 2.0
    v, w = config.max_speed, config.max_yaw_rate
    return f"""<mujoco model="clipnav_robot">
  <default>
    <default class="robot">
      <geom group="2" rgba="0.85 0.85 0.88 1" friction="0.6 0.01 0.001"/>
    </default>
  </default>
  <worldbody>
    <body name="robot" pos="0 0 0" childclass="robot">
      <joint name="robot/x" type="slide" axis="1 0 0" damping="1"/>
      <joint name="robot/y" type="slide" axis="0 1 0" damping="1"/>
      <joint name="robot/yaw" type="hinge" axis="0 0 1" damping="0.5"/>
      <geom name="robot/base" type="cylinder" size="{BASE_RADIUS} {base_half:.4f}"
            pos="0 0 {BASE_BOTTOM + base_half:.4f}" mass="20"/>
      <geom name="robot/mast" type="cylinder" size="{MAST_RADIUS} {mast_half:.4f}"
            pos="0 0 {BASE_TOP + mast_half:.4f}" mass="1" rgba="0.3 0.3 0.32 1"/>
      <geom name="robot/head" type="box" size="0.06 0.06 0.04" contype="0" conaffinity="0"
            pos="0 0 {config.camera_height:.4f}" mass="0.2" rgba="0.15 0.15 0.17 1"/>
      <geom name="robot/nose" type="box" size="0.03 0.05 0.02" contype="0" conaffinity="0"
            pos="{BASE_RADIUS:.3f} 0 {BASE_TOP - 0.02:.3f}" mass="0.05" rgba="0.9 0.3 0.1 1"/>
{cams}
    </body>
  </worldbody>
  <actuator>
    <velocity name="robot/vx" joint="robot/x" kv="400" ctrlrange="-{v} {v}" forcerange="-150 150"/>
    <velocity name="robot/vy" joint="robot/y" kv="400" ctrlrange="-{v} {v}" forcerange="-150 150"/>
    <velocity name="robot/wz" joint="robot/yaw" kv="20" ctrlrange="-{w} {w}" forcerange="-30 30"/>
  </actuator>
</mujoco>
"""
