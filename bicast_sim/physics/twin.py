"""The physics twin at run time: step the platform, apply the magnetic wrench, watch for trouble.

``Twin`` owns one MuJoCo model and data. Commands are the manipulators' joint velocities (mm/s, held
for one control interval); the tips move smoothly within it, one mocap update per chunk of at most
two physics steps (with the plugin, the whole interval runs in compiled code: ``bicast_sim.physics.stepper``).

The magnetic wrench has one entry point, ``magnetics.wrench_on_magnets``. It is applied either by
the compiled engine plugin (``bicast.magnets``, fast, allows threaded rollouts) or from Python
(the reference, about 10× slower); ``magnetics="auto"`` takes the plugin when it can be built.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from bicast_sim.errors import BicastError
from bicast_sim.physics import magnetics, plugin, units
from bicast_sim.physics.config import TwinConfig
from bicast_sim.physics.manipulator import CommandReport, Manipulators
from bicast_sim.physics.model import (
    CONTACT_COUNTERS,
    ROBOT_COLLISION_GEOM,
    ROBOT_MAGNET_SITES,
    ROBOT_SHOE_GEOM,
    TIP_BODIES,
    TIP_SITES,
    build_spec,
    robot_physics,
    tip_home_positions,
)
from bicast_sim.physics.stepper import CompiledStepper, StepperConfig

log = logging.getLogger(__name__)

MAGNETICS_MODES = ("auto", "plugin", "python")
# Tips moving more than this per physics step (mm) get their friction and refinement decided every
# step instead of every CHECK_EVERY_STEPS steps (5 µm per 2-step chunk).
FAST_TIP_STEP_MM = 0.0025
# The robot's speed and contacts are re-checked at least this often (steps).
CHECK_EVERY_STEPS = 2
# The robot counts as off the lid when its top is this far below the lid's underside (mm).
OFF_LID_GAP_MM = 0.05


class PhysicsError(BicastError, RuntimeError):
    """The simulation produced a non-finite state or MuJoCo raised a warning."""


@dataclass(frozen=True)
class MagneticReport:
    """The magnetic wrench on the robot, in model units (µN, µN·mm), world frame.

    ``torque_uNmm`` is about the robot centre. ``pitch_torque_uNmm`` is the component about the
    robot's horizontal lateral axis (nose up positive), which the planar model cannot act on.
    """

    force_uN: np.ndarray
    torque_uNmm: np.ndarray
    magnet_force_uN: np.ndarray  # (2, 3) head, tail
    pitch_torque_uNmm: float

    @property
    def vertical_force_uN(self) -> float:
        """Upward pull of the tips on the robot (presses it onto the lid when positive)."""
        return float(self.force_uN[2])

    @property
    def lateral_force_uN(self) -> float:
        return float(np.hypot(self.force_uN[0], self.force_uN[1]))


class Twin:
    """One simulated platform: phantom, robot, two manipulators with tip magnets."""

    def __init__(
        self,
        phantom,
        config: TwinConfig | None = None,
        kind: str = "planar",
        magnetics_mode: str = "auto",
        compiled_stepping: bool = True,
    ):
        """``compiled_stepping=False`` keeps the Python loop of ``advance`` with the plugin too (the
        reference that the compiled loop equals bit for bit; replaying route C it took 1.4× the
        compiled loop's time, 0.25 s against 0.175 s for 6 s simulated)."""
        if magnetics_mode not in MAGNETICS_MODES:
            raise ValueError(
                f"unknown magnetics mode {magnetics_mode!r}; expected one of {MAGNETICS_MODES}"
            )
        self.phantom = phantom
        self.config = config or TwinConfig()
        self.kind = kind
        self.magnetics_mode = self._resolve_magnetics(magnetics_mode)
        spec = build_spec(phantom, self.config, kind, magnet_plugin=self.magnetics_mode == "plugin")
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.physical = robot_physics(self.config)
        self._ids()
        self._views()
        self._stepper = self._compiled_stepper() if compiled_stepping else None
        self._plugin_wrench = (
            plugin.PluginWrench(self.data, len(self.magnet_sites))
            if self.magnetics_mode == "plugin"
            else None
        )
        min_tip_z = (
            self.config.lid_top_mm
            + self.config.manipulator.lid_clearance_mm
            + 0.5 * self.config.tip_magnet.length_mm
        )
        self.manipulators = Manipulators(
            self.config.manipulator, tip_home_positions(phantom, self.config), min_tip_z
        )
        self._warnings_seen = np.zeros(len(self.data.warning.number), dtype=int)
        self.reset()

    # ----------------------------------------------------------------------------- construction
    @staticmethod
    def _resolve_magnetics(mode: str) -> str:
        if mode == "python":
            return mode

        try:
            plugin.ensure_magnet_plugin()
            return "plugin"
        except plugin.MagnetPluginUnavailable as exc:
            if mode == "plugin":
                raise
            log.warning("magnet plugin unavailable, using the Python reference (slower): %s", exc)
            return "python"

    def _ids(self) -> None:
        m = self.model
        name2id = mujoco.mj_name2id
        self.robot_body = name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot")
        self.robot_geom = name2id(m, mujoco.mjtObj.mjOBJ_GEOM, ROBOT_COLLISION_GEOM)
        self.shoe_geom = name2id(m, mujoco.mjtObj.mjOBJ_GEOM, ROBOT_SHOE_GEOM)
        self._friction_geoms = [self.robot_geom, self.shoe_geom]
        self.lid_geom = name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "lid")
        self.floor_geom = name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.tip_geoms = np.array(
            [name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{b}_geom") for b in TIP_BODIES]
        )
        walls = [
            i
            for i in range(m.ngeom)
            if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or "").startswith("wall_")
        ]
        self.wall_geom_range = (min(walls), max(walls))
        self.tip_mocap = np.array(
            [m.body_mocapid[name2id(m, mujoco.mjtObj.mjOBJ_BODY, b)] for b in TIP_BODIES]
        )
        self.tip_sites = np.array([name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in TIP_SITES])
        self.magnet_sites = np.array(
            [name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in ROBOT_MAGNET_SITES]
        )
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "robot_x")
        self._contact_counter_adr = np.array(
            [m.sensor_adr[name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, s)] for s in CONTACT_COUNTERS]
        )
        self._z_adr = int(m.jnt_qposadr[name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "robot_z")])
        self._dof_first, self._ndof = int(m.jnt_dofadr[jid]), (4 if self.kind == "planar" else 6)
        self._half_length_mm = 0.5 * self.config.robot.length_mm
        ref, dt = self.config.refinement, float(m.opt.timestep)
        self._base_dt = dt
        self._wall_substeps = max(1, math.ceil(dt / ref.wall_contact_timestep_s - 1e-9))
        self._fast_substeps = max(1, math.ceil(dt / ref.fast_timestep_s - 1e-9))
        self._fast_speed, self._off_lid_z = ref.fast_speed_mm_s, -ref.off_lid_mm
        contact = self.config.contact
        self._mu_static, self._mu_kinetic = contact.friction, contact.kinetic_mu
        self._stick_slip = self._mu_kinetic < self._mu_static
        self._stick_speed = contact.stick_speed_mm_s
        self.qpos_adr = {
            j: m.jnt_qposadr[name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"robot_{j}")]
            for j in ("x", "y", "z", "yaw" if self.kind == "planar" else "ball")
        }

    def _views(self) -> None:
        """Views into mjData that the per-step checks read (MjData's arrays never move, and each
        attribute access would build a new view)."""
        d, dofs = self.data, slice(self._dof_first, self._dof_first + self._ndof)
        self._robot_qvel, self._robot_qacc = d.qvel[dofs], d.qacc[dofs]
        self._qpos, self._sensordata = d.qpos, d.sensordata

    @property
    def compiled_stepping(self) -> bool:
        """Whether ``advance`` runs in compiled code (``bicast_sim.physics.stepper``)."""
        return self._stepper is not None

    def _compiled_stepper(self) -> CompiledStepper | None:
        """The compiled control-interval loop, with the plugin (the Python magnetics must apply
        their wrench between ``mj_step1`` and ``mj_step2``, so they keep the Python loop)."""
        if self.magnetics_mode != "plugin":
            return None
        config = StepperConfig(
            mocap=(int(self.tip_mocap[0]), int(self.tip_mocap[1])),
            friction_geoms=(self.robot_geom, self.shoe_geom),
            dof_first=self._dof_first,
            ndof=self._ndof,
            z_qpos=self._z_adr,
            wall_counter=int(self._contact_counter_adr[0]),
            stick_slip=int(self._stick_slip),
            wall_substeps=self._wall_substeps,
            fast_substeps=self._fast_substeps,
            mu_static=self._mu_static,
            mu_kinetic=self._mu_kinetic,
            stick_speed=self._stick_speed,
            half_length=self._half_length_mm,
            fast_speed=self._fast_speed,
            off_lid_z=self._off_lid_z,
            base_dt=self._base_dt,
        )
        # The library is loaded already (``_resolve_magnetics``): this returns its path.
        return CompiledStepper(plugin.ensure_magnet_plugin(), self.model, self.data, config)

    # ----------------------------------------------------------------------------- state
    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def timestep_s(self) -> float:
        return float(self.model.opt.timestep)

    def trap_tip_positions(self, pose, left_over: str = "tail") -> np.ndarray:
        """Tip centres (2, 3) mm that hold the robot at ``pose`` (x, y, yaw): by default the left arm
        over the tail and the right arm over the head, each ``axial_offset_mm`` beyond its magnet,
        ``height_mm`` up. ``left_over="head"`` swaps the ends the arms hold (the anti-parallel robot
        is the same after a half turn, so this is the trap of the pose turned by π)."""
        if left_over not in ("tail", "head"):
            raise ValueError(f"left_over must be 'tail' or 'head', got {left_over!r}")
        x, y, yaw = (float(v) for v in pose)
        if left_over == "head":
            yaw += math.pi
        axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        reach = self.config.robot.magnet_offset_mm + self.config.tips.axial_offset_mm
        centre = np.array([x, y, self.config.tips.height_mm])
        return np.stack([centre - reach * axis, centre + reach * axis])

    def start_pose(self, target: str | None = None) -> np.ndarray:
        """Robot pose at the start of the route to ``target`` (default: the phantom's first target):
        on the centerline, its tail 0.5 mm inside the entrance, heading along the route."""
        label = target or next(iter(self.phantom.spec.targets))
        route = self.phantom.route(label)
        s = 0.5 * self.config.robot.length_mm + 0.5
        p, t = route.point_at(s), route.tangent_at(s)
        return np.array([p[0], p[1], math.atan2(t[1], t[0])])

    def reset(self, pose=None, tips_mm: np.ndarray | None = None) -> None:
        """Robot at ``pose`` (x mm, y mm, yaw rad; default ``start_pose()``) against the lid, at
        rest; tips in the trap pose over it unless ``tips_mm`` (2, 3) is given."""
        pose = self.start_pose() if pose is None else np.asarray(pose, dtype=float)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            raise ValueError(
                f"robot pose must be three finite numbers (x mm, y mm, yaw rad), got {pose}"
            )
        mujoco.mj_resetData(self.model, self.data)
        self.model.geom_friction[self._friction_geoms, 0] = self._mu_static  # at rest: stuck
        self.set_robot_pose(pose)
        tips = (
            self.trap_tip_positions(pose) if tips_mm is None else np.asarray(tips_mm, dtype=float)
        )
        self.manipulators.q_mm = self.manipulators.joints_for_tips(tips)
        self.data.mocap_pos[self.tip_mocap] = self.manipulators.tip_positions()
        mujoco.mj_forward(self.model, self.data)
        if self.magnetics_mode == "python":
            # Include the magnetic wrench in the reset state's accelerations, as the plugin does (the
            # step refinement reads them).
            self._apply_python_wrench()
            mujoco.mj_forward(self.model, self.data)
            self.data.qfrc_applied[:] = 0.0  # re-applied at every step; leave none behind
        self._warnings_seen[:] = self.data.warning.number

    def set_robot_pose(self, pose) -> None:
        x, y, yaw = (float(v) for v in pose)
        q, a = self.data.qpos, self.qpos_adr
        q[a["x"]], q[a["y"]], q[a["z"]] = x, y, 0.0
        if self.kind == "planar":
            q[a["yaw"]] = yaw
        else:
            q[a["ball"] : a["ball"] + 4] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        self.data.qvel[:] = 0.0

    def robot_pose(self) -> np.ndarray:
        """(x mm, y mm, yaw rad) of the robot centre and its head direction, from the current qpos."""
        q, a = self.data.qpos, self.qpos_adr
        if self.kind == "planar":
            yaw = math.remainder(q[a["yaw"]], 2 * math.pi)  # the hinge angle is unbounded
        else:
            head = self.robot_axis()
            yaw = math.atan2(head[1], head[0])
        return np.array([q[a["x"]], q[a["y"]], yaw])

    def robot_axis(self) -> np.ndarray:
        """Unit vector (3,) from tail to head in the world frame."""
        q, a = self.data.qpos, self.qpos_adr
        if self.kind == "planar":
            yaw = q[a["yaw"]]
            return np.array([math.cos(yaw), math.sin(yaw), 0.0])
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q[a["ball"] : a["ball"] + 4])
        return mat.reshape(3, 3)[:, 0].copy()

    def robot_height_mm(self) -> float:
        return float(self.data.qpos[self.qpos_adr["z"]])

    def robot_tilt_deg(self) -> float:
        """Angle of the robot axis out of the horizontal plane (0 in the planar model)."""
        return math.degrees(math.asin(max(-1.0, min(1.0, self.robot_axis()[2]))))

    def tips_mm(self) -> np.ndarray:
        return self.manipulators.tip_positions().copy()

    # ----------------------------------------------------------------------------- stepping
    def step(self, tip_velocity_mm_s: np.ndarray, duration_s: float) -> CommandReport:
        """Move the manipulators at joint velocity (2, 4) mm/s for ``duration_s`` of simulated time.

        The duration is rounded to a whole number of physics steps (33 steps of 1 ms for a 30 Hz
        control interval); the manipulators move for exactly the simulated time.
        """
        if not (math.isfinite(duration_s) and duration_s >= 0.5 * self.timestep_s):
            raise ValueError(
                f"duration must be at least half a timestep ({self.timestep_s} s), got {duration_s}"
            )
        n = round(duration_s / self.timestep_s)
        start = self.manipulators.tip_positions()
        report = self.manipulators.apply_velocity(tip_velocity_mm_s, n * self.timestep_s)
        end = self.manipulators.tip_positions()
        self.advance(start, end, n)
        return report

    def hold(self, duration_s: float) -> None:
        """Keep the tips still for ``duration_s``."""
        self.step(np.zeros((2, 4)), duration_s)

    def advance(self, tips_from_mm: np.ndarray, tips_to_mm: np.ndarray, n_steps: int) -> None:
        """Integrate ``n_steps`` physics steps while the tips move linearly between two positions.

        The tips move every physics step: before each step they are put where their straight path
        has them at its end (and stay there for its substeps where it is refined), so a tip moving
        at v jumps v·dt (5 µm a 1 ms step at 5 mm/s) and never sits still for several steps.

        Adaptive refinement (``TwinConfig.refinement``): while the robot touches a side wall, or
        while any point of it moves fast (a snap, up to ~0.5 m/s), each step is split into substeps
        with the contacts' time constant shortened alike, so walls stay stiff; free motion along the
        lid keeps the long base step. Friction and refinement are decided once per chunk of
        CHECK_EVERY_STEPS steps, every step while the tips move more than FAST_TIP_STEP_MM a step
        (deciding every step on slow, free routes falls into a self-sustaining 8-fold refinement
        from the robot's µm chatter against the lid: docs/limits.md).

        With the compiled plugin the whole interval is one call into ``stepper.c``
        (``bicast_sim.physics.stepper``): no Python per physics step. ``_advance_python`` is the same
        loop in Python (the Python magnetics need it, and the tests hold the compiled loop to it bit
        for bit).
        """
        start = np.asarray(tips_from_mm, dtype=float)
        delta = (np.asarray(tips_to_mm) - start) / n_steps
        per_step = float(np.abs(delta).max())
        chunk = (
            CHECK_EVERY_STEPS
            if per_step == 0
            else max(1, min(CHECK_EVERY_STEPS, int(2 * FAST_TIP_STEP_MM / per_step)))
        )
        if self._stepper is not None:
            self._stepper.advance(start, delta, n_steps, chunk)
        else:
            self._advance_python(start, delta, n_steps, chunk)
        self._check_health()

    def _advance_python(
        self, start: np.ndarray, delta: np.ndarray, n_steps: int, chunk: int
    ) -> None:
        """The reference loop of ``advance`` (``stepper.c`` does exactly this)."""
        for first in range(0, n_steps, chunk):
            k = min(chunk, n_steps - first)
            if self._stick_slip:
                self._update_friction()
            substeps = self._substeps_needed()
            if substeps > 1:
                self._refined_steps(start, delta, first, k, substeps)
            else:
                self._steps(start, delta, first, k)
        self.data.mocap_pos[self.tip_mocap] = start + n_steps * delta

    def _substeps_needed(self) -> int:
        """1, or how many substeps the next step needs (see ``advance``), from plain float reads."""
        # The speed expected at the end of the next step (velocity plus the last acceleration times a
        # step), so that a snap is refined from its first step: the robot reaches its terminal speed
        # in under a millisecond.
        v = (self._robot_qvel + self._robot_qacc * self._base_dt).tolist()
        speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        speed += math.sqrt(sum(w * w for w in v[3:])) * self._half_length_mm  # spin × half-length
        # Off the lid nothing holds the robot against the tips' pull: snaps start there.
        if speed > self._fast_speed or self._qpos[self._z_adr] < self._off_lid_z:
            return self._fast_substeps
        return self._wall_substeps if self.wall_contacts() > 0 else 1

    def _update_friction(self) -> None:
        """Static µ while the robot sticks, kinetic µ while it slides (Karnopp's model: it sticks
        while its fastest point moves slower than ``ContactConfig.stick_speed_mm_s``; the noslip
        solver then holds it up to µs·N). Checked once per chunk of ≤ CHECK_EVERY_STEPS steps."""
        v = self.data.qvel[self._dof_first : self._dof_first + self._ndof].tolist()
        speed = math.sqrt(v[0] * v[0] + v[1] * v[1])
        speed += math.sqrt(sum(w * w for w in v[3:])) * self._half_length_mm
        slides = speed > self._stick_speed
        self.model.geom_friction[self._friction_geoms, 0] = (
            self._mu_kinetic if slides else self._mu_static
        )

    def _steps(
        self, start: np.ndarray, delta: np.ndarray, first: int, k: int, substeps: int = 1
    ) -> None:
        """Steps ``first`` … ``first + k − 1`` of the interval, each as ``substeps`` MuJoCo steps of
        the model's current timestep; before each step the tips go to where their straight path
        (``start`` + steps done × ``delta``, mm) has them at its end, and stay there for its
        substeps."""
        m, d, mocap = self.model, self.data, self.tip_mocap
        for j in range(first, first + k):
            d.mocap_pos[mocap] = start + (j + 1) * delta
            for _ in range(substeps):
                if self.magnetics_mode == "python":
                    mujoco.mj_step1(m, d)
                    self._apply_python_wrench()
                    mujoco.mj_step2(m, d)
                else:
                    mujoco.mj_step(m, d)

    def _refined_steps(
        self, start: np.ndarray, delta: np.ndarray, first: int, k: int, substeps: int
    ) -> None:
        """``_steps`` with each timestep split into ``substeps`` substeps, the contacts' time
        constant scaled alike."""
        m = self.model
        dt, solref = m.opt.timestep, m.geom_solref[:, 0].copy()
        m.opt.timestep = dt / substeps
        m.geom_solref[:, 0] = solref / substeps
        try:
            self._steps(start, delta, first, k, substeps)
        finally:
            m.opt.timestep = dt
            m.geom_solref[:, 0] = solref

    def _site_frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        d = self.data
        tip_pos = d.site_xpos[self.tip_sites] * units.M_PER_MM
        # Each site's z axis (the magnetisation) is the third column of its row-major rotation.
        tip_axis = d.site_xmat[self.tip_sites].reshape(-1, 3, 3)[:, :, 2]
        mag_pos = d.site_xpos[self.magnet_sites] * units.M_PER_MM
        mag_axis = d.site_xmat[self.magnet_sites].reshape(-1, 3, 3)[:, :, 2]
        return tip_pos, tip_axis, mag_pos, mag_axis

    def _wrench(self) -> magnetics.MagnetWrench:
        tip_pos, tip_axis, mag_pos, mag_axis = self._site_frames()
        return magnetics.wrench_on_magnets(
            tip_pos, tip_axis, mag_pos, mag_axis, self.config.tip_magnet, self.config.robot.magnet
        )

    def _apply_python_wrench(self) -> None:
        m, d = self.model, self.data
        w = self._wrench()
        d.qfrc_applied[:] = 0.0
        for k, site in enumerate(self.magnet_sites):
            mujoco.mj_applyFT(
                m,
                d,
                w.force_N[k] * units.UN_PER_N,
                w.torque_Nm[k] * units.UNMM_PER_NM,
                d.site_xpos[site],
                self.robot_body,
                d.qfrc_applied,
            )

    def _check_health(self) -> None:
        d = self.data
        numbers = np.array(d.warning.number)
        new = np.flatnonzero(numbers > self._warnings_seen)
        self._warnings_seen = numbers
        if new.size:
            names = [mujoco.mjtWarning(int(i)).name for i in new]
            raise PhysicsError(f"MuJoCo warning(s) at t = {d.time:.4f} s: {', '.join(names)}")
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise PhysicsError(
                f"non-finite robot state at t = {d.time:.4f} s: qpos={d.qpos}, qvel={d.qvel}"
            )

    # ----------------------------------------------------------------------------- monitoring
    def magnetic_wrench(self) -> MagneticReport:
        """The magnetic wrench at the current state (call it at the control rate, not per physics
        step): with the plugin, its own compiled math (``plugin.PluginWrench``), else the numpy
        reference; the tests hold the two to each other. Refreshes kinematics first."""
        mujoco.mj_kinematics(self.model, self.data)
        if self._plugin_wrench is not None:  # the plugin's own math, compiled
            force_uN, torque_uNmm = self._plugin_wrench()
            force_N, torque_Nm = force_uN / units.UN_PER_N, torque_uNmm / units.UNMM_PER_NM
        else:
            w = self._wrench()
            force_N, torque_Nm = w.force_N, w.torque_Nm
        _, _, mag_pos, _ = self._site_frames()
        centre = self.data.xpos[self.robot_body] * units.M_PER_MM
        force = force_N.sum(axis=0)
        torque = (torque_Nm + magnetics.cross(mag_pos - centre, force_N)).sum(axis=0)
        axis = self.robot_axis()
        lateral = np.array([-axis[1], axis[0], 0.0])  # z × axis
        lateral_norm = np.linalg.norm(lateral)
        # Nose-up pitch is a rotation about −lateral (right-hand rule with lateral = z × axis).
        pitch = -float(torque @ lateral) / lateral_norm if lateral_norm > 1e-9 else 0.0
        return MagneticReport(
            force_uN=force * units.UN_PER_N,
            torque_uNmm=torque * units.UNMM_PER_NM,
            magnet_force_uN=force_N * units.UN_PER_N,
            pitch_torque_uNmm=pitch * units.UNMM_PER_NM,
        )

    def _robot_contacts(self) -> list[tuple[int, float]]:
        """(other geom id, normal force µN) of every active contact of the robot."""
        d = self.data
        out = []
        force = np.zeros(6)
        for i in range(d.ncon):
            g1, g2 = (int(g) for g in d.contact.geom[i])
            mine = [g for g in (g1, g2) if g in self._friction_geoms]
            if not mine:
                continue
            mujoco.mj_contactForce(self.model, d, i, force)
            out.append((g2 if g1 == mine[0] else g1, float(force[0])))
        return out

    def wall_contacts(self) -> int:
        """Number of contact points between the robot and the side walls right now (from the
        model's contact counter: the collision cylinder against anything static, which only the
        side walls reach)."""
        return int(self._sensordata[self._contact_counter_adr[0]])

    def lid_normal_force_uN(self) -> float:
        return sum(f for g, f in self._robot_contacts() if g == self.lid_geom)

    def off_lid(self) -> bool:
        """True when the robot has dropped away from the lid it should ride on."""
        return self.robot_height_mm() < -OFF_LID_GAP_MM

    def robot_axis_points_mm(self, n: int = 9) -> np.ndarray:
        """Points (n, 2) along the robot's capsule axis in the plane."""
        x, y, _ = self.robot_pose()
        axis = self.robot_axis()[:2]
        half = self.config.robot.capsule_half_length_mm
        s = np.linspace(-half, half, n)[:, None]
        return np.array([x, y]) + s * axis

    def wall_clearance_mm(self) -> float:
        """Signed distance (mm) from the robot's surface to the nearest side wall; negative inside."""
        sd = self.phantom.signed_distance_mm(self.robot_axis_points_mm())
        return float(np.min(sd) - self.config.robot.radius_mm)
