"""Offscreen rendering of the robot's four cameras (RGB, optional depth and segmentation)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from clipnav.sim.errors import RenderError
from clipnav.sim.gl import INSTALL_HINT, ensure_offscreen
from clipnav.sim.robot import CAMERA_NAMES, RobotConfig
from clipnav.sim.types import Views


@dataclass(frozen=True)
class RenderConfig:
    """fast: no shadows and no multisampling (10x faster in software rendering)."""

    fast: bool = True


class CameraRig:
    """Renders the robot's four cameras; one ``mujoco.Renderer`` per enabled mode.

    With ``RenderConfig(fast=True)`` the model's shadow map and multisampling are turned
    off in place before the renderers are made (they are read at context creation).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: RobotConfig,
        config: RenderConfig = RenderConfig(),
    ) -> None:
        self.robot = robot
        if config.fast:
            model.vis.quality.shadowsize = 0
            model.vis.quality.offsamples = 0
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, robot.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, robot.height)
        self.camera_ids = []
        for name in CAMERA_NAMES:
            cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, f"robot/cam_{name}")
            if cam_id < 0:
                raise RenderError(f"model has no camera robot/cam_{name}; is the robot included?")
            self.camera_ids.append(cam_id)
        ensure_offscreen()
        try:
            self._rgb = mujoco.Renderer(model, robot.height, robot.width)
        except Exception as exc:  # noqa: BLE001 - GL errors come in several types
            raise RenderError(
                f"could not create an offscreen renderer: {exc}. {INSTALL_HINT}"
            ) from exc
        self._depth: mujoco.Renderer | None = None
        self._seg: mujoco.Renderer | None = None
        if robot.depth:
            self._depth = mujoco.Renderer(model, robot.height, robot.width)
            self._depth.enable_depth_rendering()
        if robot.segmentation:
            self._seg = mujoco.Renderer(model, robot.height, robot.width)
            self._seg.enable_segmentation_rendering()
        # MuJoCo draws geom groups 0-2 by default; group 3 holds visual-only decoration.
        self._option = mujoco.MjvOption()
        self._option.geomgroup[3] = 1
        shape = (len(CAMERA_NAMES), robot.height, robot.width)
        self._rgb_buf = np.empty((*shape, 3), dtype=np.uint8)
        self._depth_buf = np.empty(shape, dtype=np.float32)
        self._seg_buf = np.empty(shape, dtype=np.int32)
        self._far = float(model.stat.extent * model.vis.map.zfar)

    @property
    def far(self) -> float:
        """Depth is clipped to this distance, metres (the model's extent times zfar)."""
        return self._far

    def render(self, data: mujoco.MjData, *, segmentation: bool | None = None) -> Views:
        """Render all four cameras at the state in ``data`` (call ``mj_forward`` first).

        The returned arrays are fresh copies. ``segmentation`` overrides the robot config
        for this call (a segmentation renderer is made on first use).
        """
        for i, cam in enumerate(self.camera_ids):
            self._rgb.update_scene(data, camera=cam, scene_option=self._option)
            self._rgb.render(out=self._rgb_buf[i])
        depth = seg = None
        if self._depth is not None:
            for i, cam in enumerate(self.camera_ids):
                self._depth.update_scene(data, camera=cam, scene_option=self._option)
                self._depth.render(out=self._depth_buf[i])
            depth = np.minimum(self._depth_buf, self._far).copy()
        want_seg = self.robot.segmentation if segmentation is None else segmentation
        if want_seg:
            seg = self.render_segmentation(data)
        return Views(rgb=self._rgb_buf.copy(), depth=depth, segmentation=seg)

    def render_segmentation(self, data: mujoco.MjData) -> np.ndarray:
        """(4, H, W) int32 geom ids, -1 where no geom is seen."""
        if self._seg is None:
            self._seg = mujoco.Renderer(data.model, self.robot.height, self.robot.width)
            self._seg.enable_segmentation_rendering()
        out = np.empty((len(CAMERA_NAMES), self.robot.height, self.robot.width, 2), np.int32)
        for i, cam in enumerate(self.camera_ids):
            self._seg.update_scene(data, camera=cam, scene_option=self._option)
            self._seg.render(out=out[i])
        ids = out[..., 0].copy()
        ids[out[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def close(self) -> None:
        """Free the GL contexts (needed with OSMesa before interpreter exit)."""
        for r in (self._rgb, self._depth, self._seg):
            if r is not None:
                r.close()
        self._depth = self._seg = None

    def __enter__(self) -> CameraRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
