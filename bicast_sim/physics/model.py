"""Build the MuJoCo model of the platform programmatically (MjSpec), in mm-g-s units.

Two robot models share everything else:

* ``"planar"`` (the fast main model): slide x, slide y, slide z and a yaw hinge. Pitch and roll are
  locked (the magnetic pitch torque is monitored instead); z is kept so that the robot really rides
  the lid: MuJoCo's contact gives the normal load from the vertical magnetic pull and isotropic
  (elliptic-cone) friction from it, and a robot pulled off the lid is seen, not assumed away.
* ``"free"`` (the 6-DOF check model): slides x, y, z and a ball joint. Tilting is chaotic and needs
  a 0.1 ms step; it is there to check the planar model, not for speed.

Phantom side walls are one convex box per lumen edge (a concave lumen as one mesh would collide as its
convex hull); the visual walls are one concave mesh that never collides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from bicast_sim.physics import fluid, plugin, units
from bicast_sim.physics.config import TwinConfig
from bicast_sim.physics.manipulator import ARMS, shaft_directions

ROBOT_KINDS = ("planar", "free")

# Collision bits: the robot's cylinder collides with the side walls (bit 0) and the tips (bit 1), its
# lid shoe with the lid and the floor (bit 2); the static geoms never collide with each other.
_PHANTOM_BITS = dict(contype=1, conaffinity=0)
_TIP_BITS = dict(contype=2, conaffinity=0)
_LID_BITS = dict(contype=4, conaffinity=0)
_ROBOT_BITS = dict(contype=1, conaffinity=3)
_SHOE_BITS = dict(contype=0, conaffinity=4)
_NO_COLLISION = dict(contype=0, conaffinity=0)

# Geom groups: the microscope shows 0, 1, 2 and 4; its segmentation passes hide the lid (4), and for
# the robot's full silhouette the tips and shafts (2) too. The collision walls (3) are never drawn.
GROUP_ROBOT = 0
GROUP_VISUAL = 1
GROUP_TIPS = 2
GROUP_COLLISION = 3
GROUP_LID = 4

OIL_RGBA = (0.75, 0.08, 0.08, 0.35)
WALL_RGBA = (0.86, 0.87, 0.89, 1.0)
LID_RGBA = (0.85, 0.9, 1.0, 0.12)
ROBOT_RGBA = (0.15, 0.15, 0.15, 1.0)
MAGNET_RGBA = (0.6, 0.6, 0.65, 1.0)
SHAFT_RGBA = (0.35, 0.35, 0.4, 1.0)

ROBOT_MAGNET_SITES = ("robot_magnet_head", "robot_magnet_tail")
TIP_SITES = tuple(f"tip_{arm}_magnet" for arm in ARMS)
TIP_BODIES = tuple(f"tip_{arm}" for arm in ARMS)
MICROSCOPE_CAMERA = "microscope"
# Contact counters (robot geom, reference kind, reference name): the cylinder against anything
# static (only the side walls reach it) and the shoe against the lid and the floor, read from plain
# sensordata (Twin refines its steps on a wall contact). (The walls stay geoms of the world body: on
# a static body of their own the broadphase cost 12x.)
ROBOT_COLLISION_GEOM = "robot_body"
ROBOT_SHOE_GEOM = "robot_lid_shoe"
CONTACT_COUNTERS = {
    "robot_wall_contacts": (ROBOT_COLLISION_GEOM, "body", "world"),
    "robot_lid_contacts": (ROBOT_SHOE_GEOM, "geom", "lid"),
    "robot_floor_contacts": (ROBOT_SHOE_GEOM, "geom", "floor"),
}


def _quat_z_to(direction: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) rotating +z onto ``direction``."""
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, np.asarray(direction, dtype=float))
    return quat


def _quat_yaw(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


@dataclass(frozen=True)
class PhysicalSummary:
    """Derived physical quantities of the built robot, for reports and tests."""

    mass_g: float
    volume_mm3: float
    gravcomp: float
    weight_uN: float
    buoyancy_uN: float
    yaw_damping_added_uN_mm_s: float


def robot_physics(config: TwinConfig) -> PhysicalSummary:
    """Mass, buoyancy (through gravcomp: MuJoCo's fluid model has none) and the rotational damping
    that brings MuJoCo's ellipsoid drag up to slender-body theory."""
    robot, oil = config.robot, config.oil
    mass = robot.mass_g
    buoyant_mass = oil.density_g_mm3 * robot.volume_mm3
    semi_axes_m = tuple(
        units.M_PER_MM * a for a in (robot.radius_mm, robot.radius_mm, 0.5 * robot.length_mm)
    )
    viscosity_si = oil.viscosity_g_mm_s  # g/(mm·s) equals Pa·s
    _, mujoco_rot = fluid.mujoco_ellipsoid_viscous(semi_axes_m, viscosity_si)
    reference = fluid.tirado_rod_drag(
        robot.length_mm * 1e-3, robot.diameter_mm * 1e-3, viscosity_si
    )
    added = max(0.0, reference.rotation_N_m_s - mujoco_rot)
    return PhysicalSummary(
        mass_g=mass,
        volume_mm3=robot.volume_mm3,
        gravcomp=buoyant_mass / mass,
        weight_uN=mass * units.GRAVITY_MM_S2,
        buoyancy_uN=buoyant_mass * units.GRAVITY_MM_S2,
        yaw_damping_added_uN_mm_s=units.n_m_s_to_model(added),
    )


def tip_home_positions(phantom, config: TwinConfig) -> np.ndarray:
    """Centre of travel of each tip (2, 3), mm: over the middle of the phantom at the trap height."""
    xmin, ymin, xmax, ymax = phantom.bounds_mm
    centre = np.array([0.5 * (xmin + xmax), 0.5 * (ymin + ymax), config.tips.height_mm])
    return np.stack([centre, centre])


def build_spec(
    phantom, config: TwinConfig | None = None, kind: str = "planar", magnet_plugin: bool = False
) -> mujoco.MjSpec:
    """The MjSpec of the whole platform around ``phantom`` (a ``bicast_sim.phantom.Phantom``)."""
    config = config or TwinConfig()
    if kind not in ROBOT_KINDS:
        raise ValueError(f"unknown robot model {kind!r}; expected one of {ROBOT_KINDS}")
    dt = config.planar_timestep_s if kind == "planar" else config.free_timestep_s
    spec = mujoco.MjSpec()
    spec.modelname = f"bicast_{phantom.spec.name}_{kind}"
    _set_options(spec, config, dt)
    _add_phantom(spec, phantom, config, dt)
    _add_robot(spec, config, kind, dt)
    _add_tips(spec, phantom, config)
    _add_cameras_and_lights(spec, phantom, config)
    _add_contact_counters(spec)
    _skip_static_poses(spec)
    if magnet_plugin:
        plugin.add_magnet_plugin(
            spec,
            tip_sites=TIP_SITES,
            magnet_sites=ROBOT_MAGNET_SITES,
            tip_magnet=config.tip_magnet,
            robot_magnet=config.robot.magnet,
        )
    return spec


# The body that keeps MuJoCo from recomputing the static geoms' poses (see _skip_static_poses).
STATIC_POSE_ANCHOR = "static_pose_anchor"


def _skip_static_poses(spec: mujoco.MjSpec) -> None:
    """Let MuJoCo compute the world body's geom poses once instead of at every step.

    The ~420 wall boxes are geoms of the world body: plain ``mj_kinematics`` places every one of them
    at every step (a third of a bare step's time). With the sleep flag on, MuJoCo computes static
    bodies' poses once (at ``mj_makeData``/``mj_resetData``) and skips them while its sleep filter is
    active, which it is only while some tree sleeps (``nbody_awake < nbody``). So the model gets one
    tree that is asleep from the start and never interacts: an anchor body on one slide (1 g, no
    geom, no gravity along its axis, nothing attached), initialised asleep. The robot's tree is
    never allowed to sleep (sleeping would freeze it at rest); the tips are mocap bodies, always
    awake. Results are bit for bit those without the flag (tests/physics/test_stepping.py).
    """
    spec.body("robot").sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
    spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    anchor = spec.worldbody.add_body(
        name=STATIC_POSE_ANCHOR,
        pos=[0.0, 0.0, -100.0],
        mass=1.0,
        inertia=[1.0, 1.0, 1.0],
        explicitinertial=True,
    )
    anchor.sleep = mujoco.mjtSleepPolicy.mjSLEEP_INIT
    # Horizontal: gravity has no component along it, so woken it would still stay where it is.
    anchor.add_joint(
        name=f"{STATIC_POSE_ANCHOR}_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0]
    )


def _set_options(spec: mujoco.MjSpec, config: TwinConfig, dt: float) -> None:
    opt = spec.option
    opt.timestep = dt
    # implicitfast: Euler diverges at ≥ 2 ms and RK4 gets the terminal velocity wrong (notes).
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # isotropic friction on the lid
    # Coulomb stick: the noslip post-solver takes the creep out of the soft friction cone.
    opt.noslip_iterations = config.contact.noslip_iterations
    opt.gravity = [0.0, 0.0, -units.GRAVITY_MM_S2]
    opt.density = config.oil.density_g_mm3
    opt.viscosity = config.oil.viscosity_g_mm_s
    # Length-dimensioned tolerances, set explicitly for millimetres.
    opt.ccd_tolerance = 1e-6
    spec.stat.meansize = 1.0
    spec.stat.extent = 40.0
    spec.visual.global_.offwidth = 1600
    spec.visual.global_.offheight = 1200
    spec.visual.map.znear = 0.01
    spec.compiler.degree = False


def _contact_params(config: TwinConfig, dt: float, mu: float) -> dict:
    """Contact parameters of one geom. A contact takes the larger µ of its two geoms: the phantom's
    geoms get the kinetic µ and the robot the static one, which Twin lowers while it slides."""
    c = config.contact
    return dict(
        solref=[c.timeconst_steps * dt, c.dampratio],
        solimp=list(c.solimp),
        friction=[mu, 0.005, 0.0001],
        margin=0.0,  # a margin/gap made a "ghost cushion" (notes): clearance is computed analytically
        gap=0.0,
        condim=3,
    )


def _add_phantom(spec: mujoco.MjSpec, phantom, config: TwinConfig, dt: float) -> None:
    world = spec.worldbody
    ch = config.channel
    contact = _contact_params(config, dt, config.contact.kinetic_mu)
    floor_top, lid_bottom, lid_top = config.floor_top_mm, config.lid_bottom_mm, config.lid_top_mm
    # The wall boxes reach into the lid and the floor: a capsule riding the lid must only ever meet
    # their vertical faces (at the top edge a box-capsule normal tilts and the contact chatters).
    wall_bottom, wall_top = floor_top - 0.5, lid_top
    wall_half_height = 0.5 * (wall_top - wall_bottom)
    wall_z = 0.5 * (wall_top + wall_bottom)
    for i, box in enumerate(phantom.wall_prisms(thickness_mm=ch.wall_thickness_mm)):
        world.add_geom(
            name=f"wall_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[box.half_length_mm, box.half_thickness_mm, wall_half_height],
            pos=[box.center_xy_mm[0], box.center_xy_mm[1], wall_z],
            quat=_quat_yaw(box.yaw_rad),
            group=GROUP_COLLISION,
            rgba=[0.8, 0.3, 0.3, 0.5],
            **_PHANTOM_BITS,
            **contact,
        )
    xmin, ymin, xmax, ymax = phantom.bounds_mm
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    hx, hy = 0.5 * (xmax - xmin) + ch.margin_mm, 0.5 * (ymax - ymin) + ch.margin_mm
    half_lid = 0.5 * ch.lid_thickness_mm
    world.add_geom(
        name="lid",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx, hy, half_lid],
        pos=[cx, cy, lid_bottom + half_lid],
        rgba=LID_RGBA,
        group=GROUP_LID,
        **_LID_BITS,
        **contact,
    )
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx, hy, 0.5],
        pos=[cx, cy, floor_top - 0.5],
        rgba=OIL_RGBA[:3] + (1.0,),
        group=GROUP_VISUAL,
        **_LID_BITS,
        **contact,
    )
    mesh = phantom.wall_mesh(
        height_mm=lid_bottom - floor_top, bottom_mm=floor_top, margin_mm=ch.margin_mm
    )
    spec.add_mesh(
        name="phantom_walls",
        uservert=np.asarray(mesh.vertices, dtype=np.float32).ravel(),
        userface=np.asarray(mesh.faces, dtype=np.int32).ravel(),
    )
    world.add_geom(
        name="phantom_walls_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="phantom_walls",
        rgba=WALL_RGBA,
        group=GROUP_VISUAL,
        density=0.0,
        **_NO_COLLISION,
    )


def _add_robot(spec: mujoco.MjSpec, config: TwinConfig, kind: str, dt: float) -> None:
    robot = config.robot
    summary = robot_physics(config)
    body = spec.worldbody.add_body(name="robot", pos=[0.0, 0.0, 0.0], gravcomp=summary.gravcomp)
    axes = {"x": [1.0, 0.0, 0.0], "y": [0.0, 1.0, 0.0], "z": [0.0, 0.0, 1.0]}
    for name in ("x", "y", "z"):
        body.add_joint(name=f"robot_{name}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axes[name])
    rot_damping = summary.yaw_damping_added_uN_mm_s
    if kind == "planar":
        body.add_joint(
            name="robot_yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axes["z"], damping=rot_damping
        )
    else:
        body.add_joint(name="robot_ball", type=mujoco.mjtJoint.mjJNT_BALL, damping=rot_damping)
    contact = _contact_params(config, dt, config.contact.friction)
    half = robot.capsule_half_length_mm
    # Resin body as drawn, weighed and dragged: a capsule whose bounding ellipsoid (semi-axes
    # r, r, L/2) is the fluid shape. It does not collide.
    body.add_geom(
        name="robot_shell",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[-half, 0.0, 0.0, half, 0.0, 0.0],
        size=[robot.radius_mm, 0, 0],
        density=robot.body_density_g_mm3,
        rgba=ROBOT_RGBA,
        fluid_ellipsoid=1,
        **_NO_COLLISION,
    )
    # Collision shape against the side walls and the tips: the flat-ended cylinder the rod really is
    # (Ø diameter × length, the magnets' rims at its ends; the capsule would miss each rim by
    # r(√2 − 1) along the diagonal). Massless and not drawn; fluid_ellipsoid stays on the shell (a
    # cylinder's bounding ellipsoid is the same).
    body.add_geom(
        name=ROBOT_COLLISION_GEOM,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[robot.radius_mm, 0.5 * robot.length_mm, 0],
        quat=_quat_z_to(np.array([1.0, 0.0, 0.0])),
        density=0.0,
        group=GROUP_COLLISION,
        rgba=ROBOT_RGBA,
        **_ROBOT_BITS,
        **contact,
    )
    # Against the lid and the floor: the rod lies along its whole length (a line contact), under a
    # pressure that is uniform for a rigid rod on a uniformly soft contact with symmetric loads.
    # MuJoCo's cylinder-box collider puts that line contact's two points at the rims, which would
    # resist yaw with a lever of L/2; a uniform line load's friction torque has the lever L/4 (the
    # mean |s| over the line). So the lid and floor meet this "shoe": a capsule of the body's radius
    # (the same height on the lid) whose two contacts sit at ±L/4, giving the translational
    # friction µN and the line load's yaw friction torque µN·L/4 (test_trap.py).
    lever = 0.25 * robot.length_mm
    body.add_geom(
        name=ROBOT_SHOE_GEOM,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[-lever, 0.0, 0.0, lever, 0.0, 0.0],
        size=[robot.radius_mm, 0, 0],
        density=0.0,
        group=GROUP_COLLISION,
        rgba=ROBOT_RGBA,
        **_SHOE_BITS,
        **contact,
    )
    offset = robot.magnet_offset_mm
    mag = robot.magnet
    for k, (site, sign) in enumerate(zip(ROBOT_MAGNET_SITES, (1.0, -1.0))):
        direction = np.array([sign, 0.0, 0.0])  # north poles point outwards: anti-parallel
        quat = _quat_z_to(direction)
        # the magnetisation (the site's z) may be tilted against the magnet's geometric axis
        magnetisation = _quat_z_to(np.array(config.mounting.robot_axis(k, direction)))
        # Magnets add their excess density over the resin they displace.
        body.add_geom(
            name=site.replace("robot_", "robot_geom_"),
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.5 * mag.diameter_mm, 0.5 * mag.length_mm, 0],
            pos=[sign * offset, 0.0, 0.0],
            quat=quat,
            density=robot.magnet_density_g_mm3 - robot.body_density_g_mm3,
            rgba=MAGNET_RGBA,
            **_NO_COLLISION,
        )
        body.add_site(
            name=site, pos=[sign * offset, 0.0, 0.0], quat=magnetisation, size=[0.2, 0, 0]
        )
    body.add_site(name="robot_centre", pos=[0, 0, 0], size=[0.1, 0, 0])


def _add_tips(spec: mujoco.MjSpec, phantom, config: TwinConfig) -> None:
    home = tip_home_positions(phantom, config)
    directions = shaft_directions(config.manipulator)
    tip = config.tip_magnet
    man = config.manipulator
    up = np.array([0.0, 0.0, 1.0 if config.tips.north_up else -1.0])
    for i, (arm, body_name, site, pos, d) in enumerate(
        zip(ARMS, TIP_BODIES, TIP_SITES, home, directions)
    ):
        # The body is where the stage says the tip is; the magnet may sit off it (mounting).
        body = spec.worldbody.add_body(name=body_name, pos=pos, mocap=True)
        mount = np.asarray(config.mounting.tip_offset_mm[i], dtype=float)
        body.add_geom(
            name=f"tip_{arm}_geom",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.5 * tip.diameter_mm, 0.5 * tip.length_mm, 0],
            pos=mount,
            rgba=MAGNET_RGBA,
            group=GROUP_TIPS,
            **_TIP_BITS,
        )
        axis = np.array(config.mounting.tip_axis(i, up))
        body.add_site(name=site, pos=mount, quat=_quat_z_to(axis), size=[0.2, 0, 0])
        # The shaft leaves the top of the magnet, back up along the D axis (visual only).
        top = mount + np.array([0.0, 0.0, 0.5 * tip.length_mm])
        body.add_geom(
            name=f"shaft_{arm}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=np.concatenate([top, top - man.shaft_length_mm * d]),
            size=[0.5 * man.shaft_diameter_mm, 0, 0],
            rgba=SHAFT_RGBA,
            group=GROUP_TIPS,
            **_NO_COLLISION,
        )


def _add_contact_counters(spec: mujoco.MjSpec) -> None:
    for name, (geom, kind, other) in CONTACT_COUNTERS.items():
        spec.add_sensor(
            name=name,
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname=geom,
            reftype=mujoco.mjtObj.mjOBJ_BODY if kind == "body" else mujoco.mjtObj.mjOBJ_GEOM,
            refname=other,
            intprm=[
                1,
                0,
                1,
            ],  # data "found" (the number of matching contacts), no reduction, one slot
        )


def _add_cameras_and_lights(spec: mujoco.MjSpec, phantom, config: TwinConfig) -> None:
    xmin, ymin, xmax, ymax = phantom.bounds_mm
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    spec.worldbody.add_light(
        name="microscope_ring",
        pos=[cx, cy, 80.0],
        dir=[0, 0, -1],
        castshadow=False,
        diffuse=[0.7, 0.7, 0.7],
    )
    # Top-down microscope: looks along −z, image x = world x, image up = world y. Orthographic, like a
    # telecentric microscope objective: one mm↔px scale over the whole field. Its field height (fovy,
    # in mm for an orthographic camera) is set by bicast_sim.render.Microscope for each image size.
    spec.worldbody.add_camera(
        name=MICROSCOPE_CAMERA,
        pos=[cx, cy, 60.0],
        quat=[1.0, 0.0, 0.0, 0.0],
        fovy=20.0,
        proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC,
    )
