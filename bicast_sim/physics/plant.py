"""The plant the autonomy does not know exactly: seeded, recorded variations of the real platform.

A real rig differs from its CAD model and datasheets. ``PlantRanges`` holds the documented range of
each such difference (with its source, or declared free); ``PlantRanges.draw(rng)`` gives one
``PlantParams``, the values a trial's physics uses. The planner, the pilot and the haptics keep the
**nominal** model (``TwinConfig()`` and the phantom file as drawn); only the physics twin (and what
the operator sees in the image) gets the drawn plant. Every value is written down in
``docs/plant_and_perception.md`` *before* the headroom study that uses it was run.

How each variation enters the physics:

| variation | where | effect |
|---|---|---|
| magnet remanence (tip batch, robot batch) | ``CylinderMagnet.remanence_T`` | trap force ∝ Br_tip·Br_robot |
| magnetisation tilt per magnet | site orientation (the magnet's z axis) | lateral/vertical force bias |
| tip mounting offset per arm | tip geom and site in the tip body | trap centre shifted from the stage |
| lid friction µ (static, kinetic) | ``ContactConfig`` friction | stick and lag |
| oil viscosity (temperature) | ``OilConfig.viscosity_g_mm_s`` | drag |
| channel widths (print tolerance) | each vessel's width in the phantom | where the walls really are |
| camera calibration error | the perception's mm↔px mapping | perceived pose bias |
"""

from __future__ import annotations

import math
import weakref
from collections import OrderedDict
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from bicast_sim.physics.config import ContactConfig, MountingConfig, TwinConfig
from bicast_sim.physics.magnetics import ROBOT_MAGNET, TIP_MAGNET

PLANT_MODES = ("nominal", "randomized")
# Printed phantoms (nominal phantom → width offsets → Phantom) kept per process: every condition of
# one participant and task runs on the same plant (common random numbers), so a study builds each
# printed phantom once instead of once per condition. Bounded: a population study draws thousands.
PRINTED_PHANTOMS_KEPT = 64
_PRINTED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _check_range(name: str, lo: float, hi: float) -> None:
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ValueError(f"PlantRanges.{name} must be a finite (low, high) with low ≤ high")


@dataclass(frozen=True)
class CameraCalibrationError:
    """A mis-calibrated mm↔px mapping of the microscope (the plant randomization draws one per trial).

    The system converts image positions with a mapping that differs from the true one by a relative
    scale ``scale_error`` (0.01: it takes pixels to be 1 % larger than they are), a rotation
    ``rotation_deg`` of the image axes and an ``offset_mm`` of the origin. A true position p (mm,
    microscope frame) is then perceived at ``c + (1 + scale_error)·R(rotation)·(p − c) + offset``
    about the image centre c, and the heading is turned by ``rotation_deg``. Default: no error.
    """

    scale_error: float = 0.0
    rotation_deg: float = 0.0
    offset_mm: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        offset = tuple(float(v) for v in np.ravel(self.offset_mm))
        if len(offset) != 2 or not all(map(math.isfinite, offset)):
            raise ValueError(
                f"CameraCalibrationError.offset_mm must be two finite numbers, got {self.offset_mm!r}"
            )
        object.__setattr__(self, "offset_mm", offset)
        if not (math.isfinite(self.scale_error) and abs(self.scale_error) < 0.5):
            raise ValueError(
                f"CameraCalibrationError.scale_error must be finite, in (-0.5, 0.5), got {self.scale_error!r}"
            )
        if not (math.isfinite(self.rotation_deg) and abs(self.rotation_deg) <= 45.0):
            raise ValueError(
                f"CameraCalibrationError.rotation_deg must be finite, in [-45, 45], got {self.rotation_deg!r}"
            )

    @property
    def is_identity(self) -> bool:
        return self.scale_error == 0.0 and self.rotation_deg == 0.0 and self.offset_mm == (0.0, 0.0)

    def apply(self, pose, centre_mm) -> np.ndarray:
        """The perceived pose (3,) of a measured ``pose`` (x mm, y mm, yaw rad); ``centre_mm`` (2,)
        is the image centre."""
        pose = np.asarray(pose, dtype=float)
        if self.is_identity:
            return pose.copy()
        c = np.asarray(centre_mm, dtype=float)
        a = math.radians(self.rotation_deg)
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        xy = c + (1.0 + self.scale_error) * rot @ (pose[:2] - c) + np.asarray(self.offset_mm)
        return np.array([xy[0], xy[1], math.remainder(pose[2] + a, 2 * math.pi)])


@dataclass(frozen=True)
class PlantParams:
    """One drawn plant (the nominal one by default). Units in the names; per-arm values left, right;
    per-robot-magnet values head (+x end), tail."""

    tip_remanence_T: float = TIP_MAGNET.remanence_T
    robot_remanence_T: float = ROBOT_MAGNET.remanence_T
    mounting: MountingConfig = field(default_factory=MountingConfig)
    lid_friction_static: float = ContactConfig().friction
    lid_friction_kinetic: float = ContactConfig().friction
    oil_temperature_C: float = 25.0
    width_offset_mm: tuple[float, ...] = ()  # per vessel of the phantom file, in file order
    camera: CameraCalibrationError = field(default_factory=CameraCalibrationError)

    def __post_init__(self) -> None:
        for name in (
            "tip_remanence_T",
            "robot_remanence_T",
            "lid_friction_static",
            "lid_friction_kinetic",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"PlantParams.{name} must be finite and > 0, got {v!r}")
        if self.lid_friction_kinetic > self.lid_friction_static + 1e-12:
            raise ValueError("PlantParams: kinetic lid friction must not exceed the static one")
        if not all(math.isfinite(w) and abs(w) < 0.5 for w in self.width_offset_mm):
            raise ValueError("PlantParams.width_offset_mm: each must be finite and within ±0.5 mm")
        if not -20.0 <= self.oil_temperature_C <= 60.0:
            raise ValueError(
                f"PlantParams.oil_temperature_C out of [−20, 60] °C: {self.oil_temperature_C}"
            )

    @property
    def viscosity_factor(self) -> float:
        """Oil viscosity relative to its 25 °C rating (``VISCOSITY_SLOPE_PER_K``)."""
        return math.exp(VISCOSITY_SLOPE_PER_K * (self.oil_temperature_C - 25.0))

    def twin_config(self, nominal: TwinConfig | None = None) -> TwinConfig:
        """The physics configuration of this plant: ``nominal`` with the drawn values put in."""
        base = nominal or TwinConfig()
        oil = replace(base.oil, viscosity_g_mm_s=base.oil.viscosity_g_mm_s * self.viscosity_factor)
        contact = replace(
            base.contact,
            friction=self.lid_friction_static,
            kinetic_friction=self.lid_friction_kinetic,
        )
        robot = replace(
            base.robot, magnet=replace(base.robot.magnet, remanence_T=self.robot_remanence_T)
        )
        return replace(
            base,
            oil=oil,
            contact=contact,
            robot=robot,
            tip_magnet=replace(base.tip_magnet, remanence_T=self.tip_remanence_T),
            mounting=self.mounting,
        )

    def phantom(self, nominal_phantom):
        """The phantom as printed: each vessel's width changed by its offset (the centerlines stay)."""
        from bicast_sim.phantom import Phantom

        if not self.width_offset_mm:
            return nominal_phantom
        spec = nominal_phantom.spec
        if len(self.width_offset_mm) != len(spec.vessels):
            raise ValueError(
                f"PlantParams.width_offset_mm has {len(self.width_offset_mm)} values for the "
                f"{len(spec.vessels)} vessels of phantom {spec.name!r}"
            )
        printed = _PRINTED.setdefault(nominal_phantom, OrderedDict())
        key = tuple(self.width_offset_mm)
        if key in printed:
            printed.move_to_end(key)
            return printed[key]
        vessels = tuple(
            replace(v, width_start_mm=v.width_start_mm + d, width_end_mm=v.width_end_mm + d)
            for v, d in zip(spec.vessels, self.width_offset_mm)
        )
        printed[key] = Phantom(replace(spec, vessels=vessels))
        if len(printed) > PRINTED_PHANTOMS_KEPT:
            printed.popitem(last=False)
        return printed[key]

    def row(self) -> dict:
        """Flat ``plant_*`` columns for a trial row (mm, deg, T, °C)."""
        m = self.mounting
        out = {
            "plant_tip_remanence_T": self.tip_remanence_T,
            "plant_robot_remanence_T": self.robot_remanence_T,
            "plant_lid_friction_static": self.lid_friction_static,
            "plant_lid_friction_kinetic": self.lid_friction_kinetic,
            "plant_oil_temperature_C": self.oil_temperature_C,
            "plant_viscosity_factor": self.viscosity_factor,
        }
        for i, arm in enumerate(("left", "right")):
            for j, axis in enumerate("xyz"):
                out[f"plant_tip_offset_{arm}_{axis}_mm"] = m.tip_offset_mm[i][j]
            out[f"plant_tip_tilt_{arm}_deg"] = m.tip_tilt_deg[i][0]
        for i, end in enumerate(("head", "tail")):
            out[f"plant_robot_tilt_{end}_deg"] = m.robot_tilt_deg[i][0]
        out["plant_width_offset_rms_mm"] = (
            float(np.sqrt(np.mean(np.square(self.width_offset_mm))))
            if self.width_offset_mm
            else 0.0
        )
        out["plant_camera_scale_error"] = self.camera.scale_error
        out["plant_camera_rotation_deg"] = self.camera.rotation_deg
        out["plant_camera_offset_x_mm"] = self.camera.offset_mm[0]
        out["plant_camera_offset_y_mm"] = self.camera.offset_mm[1]
        return out

    def as_dict(self) -> dict:
        return asdict(self)


NOMINAL = PlantParams()

# Silicone oil (PDMS) viscosity falls with temperature. Its viscosity–temperature coefficient
# VTC = 1 − η(99 °C)/η(38 °C) is ≈ 0.6 for dimethyl silicone oils of ≥ 100 cSt (Shin-Etsu KF-96
# technical data, "粘度温度係数"), so ln(η) falls by ln(0.4)/61 K ≈ −1.5 % per kelvin (exponential
# in T over that span, an approximation near room temperature).
VISCOSITY_SLOPE_PER_K = math.log(0.4) / 61.0


@dataclass(frozen=True)
class PlantRanges:
    """The range each plant variation is drawn from (uniform unless named), with its source.

    Remanence (T): NdFeB grade tables give Br 1.28–1.32 T for N42 and 1.42–1.48 T for N52 (e.g. the
        sintered-NdFeB grade tables of magnet makers); the Bi-CAST paper names no grade, so a batch's
        Br is drawn over N42–N52. One value for the two tip magnets (one batch), one for the two robot
        magnets. The nominal model keeps 1.3 T.
    Magnetisation tilt (deg): angle between a magnet's magnetisation and its geometric axis, drawn
        |N(0, σ)| capped at ``tilt_max_deg``, uniform azimuth. Makers state the magnetisation
        direction to within a few degrees (±2–5° is the tolerance commonly quoted for axially
        magnetised cylinders): σ 1.5°, cap 5°. Declared: the values are a tolerance class, not a
        measurement of the paper's magnets.
    Tip mounting offset (mm): where each tip magnet really sits relative to the stage position the
        manipulator reports (a Ø1 × 2 mm magnet glued to a shaft by hand): N(0, σ) per axis, σ 0.1 mm
        in x, y and 0.05 mm in z. FREE (no source): the order of a hand-glued 1 mm part.
    Lid friction µ: resin against resin lubricated by silicone oil; boundary-lubricated polymer
        pairs show µ ≈ 0.1–0.3. Kinetic µ uniform in [0.12, 0.25] (the nominal 0.2 inside); static
        = kinetic × uniform [1.0, 1.3]. FREE within that literature range (no measurement of this
        resin pair); docs/notes/PHYSICS_NOTES.md: µ ≤ 0.3 keeps the trap.
    Oil temperature (°C): uniform 20–26 °C (a lab without climate control; FREE), through
        ``VISCOSITY_SLOPE_PER_K`` (sourced) → viscosity factor 0.985–1.078 of the 25 °C rating.
    Channel width (mm): SLA print tolerance; desktop SLA printers quote dimensional accuracy of
        about ±0.1 mm on features of this size (maker specifications; FREE within that): each
        vessel's width offset N(0, 0.05 mm) capped at ±0.1 mm, the same along the vessel.
    Camera calibration (the registration of the microscope image to the phantom model): scale
        error N(0, 0.3 %), rotation N(0, 0.3°), offset N(0, 0.03 mm) per axis (≈ 1–2 px of the
        1600 × 1200 image at 0.0125 mm/px after a fiducial registration). FREE.
    """

    remanence_T: tuple[float, float] = (1.28, 1.48)
    tilt_sd_deg: float = 1.5
    tilt_max_deg: float = 5.0
    tip_offset_sd_mm: tuple[float, float, float] = (0.1, 0.1, 0.05)
    lid_friction_kinetic: tuple[float, float] = (0.12, 0.25)
    static_over_kinetic: tuple[float, float] = (1.0, 1.3)
    oil_temperature_C: tuple[float, float] = (20.0, 26.0)
    width_sd_mm: float = 0.05
    width_max_mm: float = 0.1
    camera_scale_sd: float = 0.003
    camera_rotation_sd_deg: float = 0.3
    camera_offset_sd_mm: float = 0.03

    def __post_init__(self) -> None:
        for name in (
            "remanence_T",
            "lid_friction_kinetic",
            "static_over_kinetic",
            "oil_temperature_C",
        ):
            _check_range(name, *getattr(self, name))
        sds = (
            self.tilt_sd_deg, self.tilt_max_deg, *self.tip_offset_sd_mm, self.width_sd_mm,
            self.width_max_mm, self.camera_scale_sd, self.camera_rotation_sd_deg, self.camera_offset_sd_mm,
        )  # fmt: skip
        if not all(math.isfinite(v) and v >= 0 for v in sds):
            raise ValueError("PlantRanges: spreads must be finite and ≥ 0")
        if (
            self.remanence_T[0] <= 0
            or self.lid_friction_kinetic[0] <= 0
            or self.static_over_kinetic[0] < 1
        ):
            raise ValueError("PlantRanges: remanence and friction > 0, static/kinetic ≥ 1")

    def draw(self, rng: np.random.Generator, n_vessels: int = 0) -> PlantParams:
        """One plant from ``rng`` (the same draws in the same order for every phantom size)."""

        def tilt() -> tuple[float, float]:
            polar = min(abs(float(rng.normal(0.0, self.tilt_sd_deg))), self.tilt_max_deg)
            return (polar, float(rng.uniform(0.0, 360.0)))

        tip_br, robot_br = (float(rng.uniform(*self.remanence_T)) for _ in range(2))
        mounting = MountingConfig(
            tip_offset_mm=tuple(
                tuple(float(rng.normal(0.0, sd)) for sd in self.tip_offset_sd_mm) for _ in range(2)
            ),
            tip_tilt_deg=(tilt(), tilt()),
            robot_tilt_deg=(tilt(), tilt()),
        )
        mu_k = float(rng.uniform(*self.lid_friction_kinetic))
        mu_s = mu_k * float(rng.uniform(*self.static_over_kinetic))
        temperature = float(rng.uniform(*self.oil_temperature_C))
        camera = CameraCalibrationError(
            scale_error=float(rng.normal(0.0, self.camera_scale_sd)),
            rotation_deg=float(rng.normal(0.0, self.camera_rotation_sd_deg)),
            offset_mm=(
                float(rng.normal(0.0, self.camera_offset_sd_mm)),
                float(rng.normal(0.0, self.camera_offset_sd_mm)),
            ),
        )
        # Widths last, so that the other draws do not depend on the phantom's vessel count.
        widths = tuple(
            float(np.clip(rng.normal(0.0, self.width_sd_mm), -self.width_max_mm, self.width_max_mm))
            for _ in range(n_vessels)
        )
        return PlantParams(
            tip_remanence_T=tip_br,
            robot_remanence_T=robot_br,
            mounting=mounting,
            lid_friction_static=mu_s,
            lid_friction_kinetic=mu_k,
            oil_temperature_C=temperature,
            width_offset_mm=widths,
            camera=camera,
        )


def plant_for(
    mode: str | PlantRanges | PlantParams, seed: int | None, n_vessels: int
) -> PlantParams:
    """The plant of an episode: ``"nominal"``, a fixed ``PlantParams``, or one drawn from ``seed``
    (``"randomized"`` = the default ``PlantRanges``)."""
    if isinstance(mode, PlantParams):
        return mode
    if isinstance(mode, str):
        if mode not in PLANT_MODES:
            raise ValueError(
                f"unknown plant {mode!r}: use one of {PLANT_MODES}, PlantRanges or PlantParams"
            )
        if mode == "nominal":
            return NOMINAL
        mode = PlantRanges()
    if not isinstance(mode, PlantRanges):
        raise TypeError(
            f"plant must be a name, PlantRanges or PlantParams, got {type(mode).__name__}"
        )
    words = [0x91A27] if seed is None else [0x91A27, int(seed)]
    return mode.draw(np.random.default_rng(words), n_vessels)
