"""The top-down microscope: MuJoCo's offscreen renderer on the twin's orthographic camera.

One ``Microscope`` renders one image size. Its field of view covers the phantom's lumen plus a margin
at that image's aspect ratio, with square pixels, so ``calibration`` maps mm↔px exactly as
``Phantom.free_space_mask`` does for the same size. Frames are RGB uint8 (H, W, 3), row 0 at the top
(largest y).

Segmentation passes give the robot's **visible** mask (what the camera sees of it, with the tips and
shafts in front) and its full **silhouette** (the same view with the occluders hidden); their ratio
is the occlusion degree, the safety metric IoU the later issues build on.

The MuJoCo renderer (an OpenGL context: EGL headless with ``MUJOCO_GL=egl``) is created on first use,
so an environment that never renders never opens one, and each vector-env worker opens its own.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass

import mujoco
import numpy as np

from bicast_sim.phantom import PixelCalibration
from bicast_sim.physics.model import GROUP_COLLISION, GROUP_LID, GROUP_TIPS, MICROSCOPE_CAMERA


def _load_llvm_users_before_gl() -> None:
    """Import triton (pulled in by torch's CUDA builds, loaded by ``torchvision.ops``) before the
    first GL context. Mesa's software renderer (llvmpipe) loads its own LLVM; triton's bundled LLVM
    then crashes in its static initialisers if it is loaded second (a segfault in
    ``llvm::DebugCounter``, reproduced here with torch 2.14.1 and Mesa 22). Loaded first, both work."""
    if importlib.util.find_spec("triton") is not None:
        importlib.import_module("triton")


# Beyond the lumen's bounding box the field of view shows this much wall (mm).
FIELD_MARGIN_MM = 2.0


@dataclass(frozen=True)
class RobotMasks:
    """Boolean (H, W) masks of the robot in one frame."""

    visible: np.ndarray
    silhouette: np.ndarray

    @property
    def occluded_fraction(self) -> float:
        """Share of the silhouette hidden behind the tips and shafts (0 when nothing hides it)."""
        total = int(self.silhouette.sum())
        return 0.0 if total == 0 else 1.0 - int((self.visible & self.silhouette).sum()) / total

    @property
    def visible_iou(self) -> float:
        """IoU of the visible mask with the silhouette (1 − occluded fraction for nested masks)."""
        union = int((self.visible | self.silhouette).sum())
        return 0.0 if union == 0 else int((self.visible & self.silhouette).sum()) / union


class Microscope:
    """Renders the twin's microscope view at one resolution (``width_px`` × ``height_px``)."""

    def __init__(
        self, twin, width_px: int = 1600, height_px: int = 1200, multisamples: int | None = None
    ):
        """``multisamples``: MSAA samples of its GL context (None: the model's
        ``vis.quality.offsamples``, 4; 0 renders without anti-aliasing: a 224 px frame took 3.7 ms
        instead of 9.4 on Mesa's software renderer, ``benchmarks/paper/policy_frame_check.py``)."""
        if multisamples is not None and (
            isinstance(multisamples, bool)
            or not isinstance(multisamples, (int, np.integer))
            or not 0 <= multisamples <= 16
        ):
            raise ValueError(
                f"multisamples must be an integer in [0, 16] or None, got {multisamples!r}"
            )
        self.multisamples = None if multisamples is None else int(multisamples)
        for name, value in (("width_px", width_px), ("height_px", height_px)):
            if not isinstance(value, (int, np.integer)) or value < 16:
                raise ValueError(f"microscope {name} must be an integer ≥ 16, got {value!r}")
        model = twin.model
        if width_px > model.vis.global_.offwidth or height_px > model.vis.global_.offheight:
            raise ValueError(
                f"microscope image {width_px}×{height_px} exceeds the model's offscreen buffer "
                f"{model.vis.global_.offwidth}×{model.vis.global_.offheight}"
            )
        self.twin = twin
        self.width_px, self.height_px = int(width_px), int(height_px)
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, MICROSCOPE_CAMERA)
        self.calibration, self.field_height_mm = self._field(twin.phantom)
        self.robot_geoms = np.array(
            [g for g in range(model.ngeom) if model.geom_bodyid[g] == twin.robot_body],
            dtype=np.int32,
        )
        self.tip_geoms = np.flatnonzero(model.geom_group == GROUP_TIPS).astype(np.int32)
        self._renderer: mujoco.Renderer | None = None

    def _field(self, phantom) -> tuple[PixelCalibration, float]:
        xmin, ymin, xmax, ymax = phantom.bounds_mm
        width_mm = xmax - xmin + 2 * FIELD_MARGIN_MM
        height_mm = ymax - ymin + 2 * FIELD_MARGIN_MM
        mm_per_px = max(width_mm / self.width_px, height_mm / self.height_px)
        cam = self.twin.model.cam_pos[self.camera_id]
        origin = (
            cam[0] - 0.5 * self.width_px * mm_per_px,
            cam[1] + 0.5 * self.height_px * mm_per_px,
        )
        return PixelCalibration(origin_mm=origin, mm_per_px=mm_per_px), mm_per_px * self.height_px

    def calibration_bounds_mm(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the field of view, for ``Phantom.free_space_mask``."""
        (x0, y1), mm = self.calibration.origin_mm, self.calibration.mm_per_px
        return (x0, y1 - mm * self.height_px, x0 + mm * self.width_px, y1)

    @property
    def renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            _load_llvm_users_before_gl()
            quality = self.twin.model.vis.quality
            saved = quality.offsamples
            if self.multisamples is not None:
                quality.offsamples = self.multisamples  # read once, when the context is made
            try:
                self._renderer = mujoco.Renderer(self.twin.model, self.height_px, self.width_px)
            finally:
                quality.offsamples = saved
        return self._renderer

    def _scene(self, hidden_groups: tuple[int, ...]) -> mujoco.Renderer:
        renderer = self.renderer
        # Several microscopes (policy and full size) share one model: set this one's field each time.
        self.twin.model.cam_fovy[self.camera_id] = self.field_height_mm
        option = mujoco.MjvOption()
        for group in (GROUP_COLLISION, *hidden_groups):
            option.geomgroup[group] = 0
        renderer.update_scene(self.twin.data, camera=self.camera_id, scene_option=option)
        return renderer

    def rgb(self) -> np.ndarray:
        """The microscope frame (H, W, 3) uint8."""
        renderer = self._scene(())
        return renderer.render().copy()

    def robot_masks(self) -> RobotMasks:
        """Visible mask and full silhouette of the robot (two segmentation passes)."""
        visible = self._geom_pixels(self.robot_geoms, hidden_groups=(GROUP_LID,))
        silhouette = self._geom_pixels(self.robot_geoms, hidden_groups=(GROUP_LID, GROUP_TIPS))
        return RobotMasks(visible=visible, silhouette=silhouette)

    def tips_mask(self) -> np.ndarray:
        """Boolean (H, W) mask of the tip magnets and shafts as the camera sees them."""
        return self._geom_pixels(self.tip_geoms, hidden_groups=(GROUP_LID,))

    def _geom_pixels(self, geoms: np.ndarray, hidden_groups: tuple[int, ...]) -> np.ndarray:
        renderer = self._scene(hidden_groups)
        renderer.enable_segmentation_rendering()
        try:
            seg = renderer.render()
        finally:
            renderer.disable_segmentation_rendering()
        # (compare with a plain int: against the pybind enum numpy falls back to Python objects)
        return (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & np.isin(seg[..., 0], geoms)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __del__(self) -> None:  # the GL context must not outlive the process's EGL display
        try:
            self.close()
        except Exception:  # noqa: BLE001 (a finalizer must not raise, whatever failed)
            pass
