"""The compiled plugin ``bicast.magnets`` against the reference ``magnetics.wrench_on_magnets``.

A tiny mm-g-s model: two mocap tip bodies with sites (z axis = tip magnetisation), a 4 mm robot
on slide×3 + ball joints with two anti-parallel magnet sites at ±1.5 mm along its x axis, tips
~3 mm above and 2.5 mm out along the axis. The reference path computes the wrench from the site
poses (mm → m) and applies it with ``mj_applyFT`` (µN, µN·mm) into a zeroed array.
"""

from __future__ import annotations

import copy

import mujoco
import mujoco.batch
import mujoco.rollout
import numpy as np
import pytest

from bicast_sim.physics import plugin
from bicast_sim.physics.magnetics import (
    ROBOT_MAGNET,
    TIP_MAGNET,
    CylinderMagnet,
    wrench_on_magnets,
)
from bicast_sim.physics.plugin import MagnetPluginUnavailable, add_magnet_plugin

TIP_SITES = ("tip_a", "tip_b")
MAGNET_SITES = ("head", "tail")
TIP_NOMINAL_MM = np.array([[2.5, 0.0, 3.0], [-2.5, 0.0, 3.0]])
_C45 = np.cos(np.pi / 4)
# Site z axis along the robot's +x (head) and -x (tail): rotations of ±90° about y.
HEAD_QUAT = np.array([_C45, 0.0, _C45, 0.0])
TAIL_QUAT = np.array([_C45, 0.0, -_C45, 0.0])
# Tip a points down, tip b up: each roughly pulls its magnet's pole towards it.
TIP_QUATS = np.array([[0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])


def build_spec(
    with_plugin: bool = True,
    si: bool = False,
    tip_magnet: CylinderMagnet = TIP_MAGNET,
    robot_magnet: CylinderMagnet = ROBOT_MAGNET,
) -> mujoco.MjSpec:
    """The test model in mm-g-s, or with ``si`` the same geometry in m-kg-s (units check)."""
    scale = 1e-3 if si else 1.0  # model length unit in mm
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = 1e-4  # s
    for name, pos, quat in zip(TIP_SITES, TIP_NOMINAL_MM, TIP_QUATS):
        body = spec.worldbody.add_body(name=name, mocap=True, pos=scale * pos, quat=quat)
        body.add_site(name=name, size=[scale * 0.5, 0, 0])
    robot = spec.worldbody.add_body(name="robot")
    for axis, name in zip(np.eye(3), "xyz"):
        # A soft tether (µN/mm) and drag (µN per mm/s) keep the robot away from the tips' charges;
        # only the mm-g-s model is ever stepped.
        robot.add_joint(
            name=f"slide_{name}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=axis,
            stiffness=3e5,
            damping=1000.0,
        )
    robot.add_joint(name="ball", type=mujoco.mjtJoint.mjJNT_BALL, damping=5000.0)  # µN·mm per rad/s
    robot.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        size=[scale * 0.5, scale * 1.5, 0.0],  # Ø1 x 4 mm
        quat=HEAD_QUAT,
        density=7.5e3 if si else 7.5e-3,  # NdFeB, kg/m³ or g/mm³
        contype=0,
        conaffinity=0,
    )
    robot.add_site(name="head", pos=[scale * 1.5, 0, 0], quat=HEAD_QUAT)
    robot.add_site(name="tail", pos=[scale * -1.5, 0, 0], quat=TAIL_QUAT)
    if with_plugin:
        add_magnet_plugin(
            spec,
            TIP_SITES,
            MAGNET_SITES,
            tip_magnet,
            robot_magnet,
            length_unit_m=1.0 if si else 1e-3,
            force_unit_N=1.0 if si else 1e-6,
        )
    return spec


def site_ids(model: mujoco.MjModel, names) -> np.ndarray:
    return np.array([model.site(n).id for n in names])


def reference_qfrc(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    tip_magnet: CylinderMagnet = TIP_MAGNET,
    robot_magnet: CylinderMagnet = ROBOT_MAGNET,
) -> np.ndarray:
    """Generalised force (µN, µN·mm) of the reference wrench at the current site poses."""
    tips, mags = site_ids(model, TIP_SITES), site_ids(model, MAGNET_SITES)

    def axis(ids):
        return data.site_xmat[ids].reshape(-1, 3, 3)[:, :, 2]

    wrench = wrench_on_magnets(
        1e-3 * data.site_xpos[tips],
        axis(tips),
        1e-3 * data.site_xpos[mags],
        axis(mags),
        tip_magnet,
        robot_magnet,
    )
    out = np.zeros(model.nv)
    for k, sid in enumerate(mags):
        force_uN = wrench.force_N[k] / 1e-6
        torque_uNmm = wrench.torque_Nm[k] / 1e-9
        mujoco.mj_applyFT(
            model,
            data,
            force_uN,
            torque_uNmm,
            data.site_xpos[sid].copy(),
            model.site_bodyid[sid],
            out,
        )
    return out


def random_unit_quat(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def randomise(model, data, rng: np.random.Generator) -> None:
    data.qpos[:3] = rng.uniform(-0.7, 0.7, size=3)  # mm
    data.qpos[3:7] = random_unit_quat(rng, 1)[0]
    data.qvel[:] = 0.0
    data.mocap_pos[:] = TIP_NOMINAL_MM + rng.uniform(-0.7, 0.7, size=(2, 3))
    data.mocap_quat[:] = random_unit_quat(rng, 2)


def magnet_part(data: mujoco.MjData) -> np.ndarray:
    """The plugin's share of qfrc_passive (no gravity compensation or fluid forces here)."""
    return data.qfrc_passive - data.qfrc_spring - data.qfrc_damper


def assert_close(actual, expected, rtol=1e-9):
    """Relative to the largest entry, so that components that nearly cancel do not dominate."""
    scale = np.max(np.abs(expected))
    assert scale > 0
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=rtol * scale)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_spec().compile()


@pytest.fixture(scope="module")
def bare_model() -> mujoco.MjModel:
    return build_spec(with_plugin=False).compile()


def tip_path(nstep: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Mocap positions (nstep, 2, 3) mm on small circles and slowly turning quats (nstep, 2, 4)."""
    t = dt * np.arange(1, nstep + 1)
    w = 2 * np.pi * 40.0  # rad/s
    circle = 0.4 * np.stack([np.cos(w * t) - 1, np.sin(w * t), 0 * t], axis=-1)  # mm
    pos = TIP_NOMINAL_MM[None] + np.stack([circle, -circle], axis=1)
    angle = 0.3 * np.sin(w * t)
    turn = np.stack([np.cos(angle / 2), np.sin(angle / 2), 0 * t, 0 * t], axis=-1)
    quat = np.empty((nstep, 2, 4))
    for i in range(2):
        for k in range(nstep):
            mujoco.mju_mulQuat(quat[k, i], turn[k], TIP_QUATS[i])
    return pos, quat


# -------------------------------------------------------------------------------------------------


def test_library_is_cached_by_version_and_loaded_once():
    path = plugin.ensure_magnet_plugin()
    assert path == plugin.ensure_magnet_plugin()
    assert path.is_file() and path.parent == plugin.cache_dir()
    assert f"mujoco{mujoco.__version__}" in path.name


def test_spec_has_one_extension_instance(model):
    assert model.nplugin == 1
    attrs = bytes(model.plugin_attr).split(b"\0")
    assert b"tip_a tip_b" in attrs and b"head tail" in attrs


def test_qfrc_matches_reference_at_random_poses(model):
    rng = np.random.default_rng(0)
    data = mujoco.MjData(model)
    for _ in range(25):
        randomise(model, data, rng)
        mujoco.mj_forward(model, data)
        expected = reference_qfrc(model, data)
        assert np.linalg.norm(expected[:3]) > 10.0  # µN: a real load, not a vacuum
        assert_close(magnet_part(data), expected)


def test_monitored_wrench_is_the_applied_one(model):
    """``PluginWrench`` (the plugin's math, read without applying it) gives each magnet's force and
    torque as the reference computes them from the same site poses, in µN and µN·mm."""
    rng = np.random.default_rng(1)
    data = mujoco.MjData(model)
    read = plugin.PluginWrench(data, len(MAGNET_SITES))
    for _ in range(10):
        randomise(model, data, rng)
        mujoco.mj_kinematics(model, data)
        force_uN, torque_uNmm = read()
        tips = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in TIP_SITES]
        mags = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in MAGNET_SITES]
        expected = wrench_on_magnets(
            data.site_xpos[tips] * 1e-3,
            data.site_xmat[tips].reshape(-1, 3, 3)[:, :, 2],
            data.site_xpos[mags] * 1e-3,
            data.site_xmat[mags].reshape(-1, 3, 3)[:, :, 2],
            TIP_MAGNET,
            ROBOT_MAGNET,
        )
        assert np.linalg.norm(force_uN) > 10.0
        assert_close(force_uN, expected.force_N * 1e6)
        assert_close(torque_uNmm, expected.torque_Nm * 1e9)
    with pytest.raises(MagnetPluginUnavailable, match="reports -1 magnets"):
        plugin.PluginWrench(data, 2, instance=1)()


def test_other_magnets_and_si_units_pass_through():
    """Non-default magnets reach the C side; the same geometry in SI units scales exactly."""
    tip = CylinderMagnet(diameter_mm=1.5, length_mm=3.0, remanence_T=1.2)
    robot = CylinderMagnet(diameter_mm=0.8, length_mm=1.2, remanence_T=1.4)
    mm = build_spec(tip_magnet=tip, robot_magnet=robot).compile()
    si = build_spec(si=True, tip_magnet=tip, robot_magnet=robot).compile()
    d_mm, d_si = mujoco.MjData(mm), mujoco.MjData(si)
    rng = np.random.default_rng(1)
    randomise(mm, d_mm, rng)
    d_si.qpos[:] = d_mm.qpos
    d_si.qpos[:3] *= 1e-3
    d_si.mocap_pos[:] = 1e-3 * d_mm.mocap_pos
    d_si.mocap_quat[:] = d_mm.mocap_quat
    mujoco.mj_forward(mm, d_mm)
    mujoco.mj_forward(si, d_si)
    assert_close(magnet_part(d_mm), reference_qfrc(mm, d_mm, tip, robot))
    # slides: N = 1e-6 µN; ball: N·m = 1e-9 µN·mm
    assert_close(magnet_part(d_si), magnet_part(d_mm) * np.r_[[1e-6] * 3, [1e-9] * 3])


@pytest.mark.parametrize("integrator", ["EULER", "IMPLICITFAST"])  # the twin uses implicitfast
def test_trajectory_matches_python_loop(integrator):
    model, bare_model = build_spec().compile(), build_spec(with_plugin=False).compile()
    for m in (model, bare_model):
        m.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator}")
    nstep = 500
    pos, quat = tip_path(nstep, model.opt.timestep)
    d_plugin, d_python = mujoco.MjData(model), mujoco.MjData(bare_model)
    for d in (d_plugin, d_python):
        d.qpos[3:7] = [np.cos(0.2), 0.0, 0.0, np.sin(0.2)]  # yawed 0.4 rad
    q_plugin, q_python = np.empty((nstep, model.nq)), np.empty((nstep, model.nq))
    for k in range(nstep):
        d_plugin.mocap_pos[:], d_plugin.mocap_quat[:] = pos[k], quat[k]
        mujoco.mj_step(model, d_plugin)
        q_plugin[k] = d_plugin.qpos

        d_python.mocap_pos[:], d_python.mocap_quat[:] = pos[k], quat[k]
        mujoco.mj_step1(bare_model, d_python)
        d_python.qfrc_applied[:] = reference_qfrc(bare_model, d_python)
        mujoco.mj_step2(bare_model, d_python)
        q_python[k] = d_python.qpos

    # real, smooth motion: the forces change along the path, the robot stays clear of the tips
    travel_mm = np.linalg.norm(q_plugin[-1, :3] - q_plugin[0, :3])
    turn_rad = 2 * np.arccos(min(1.0, abs(q_plugin[-1, 3:] @ q_plugin[0, 3:])))
    assert 0.01 < travel_mm < 0.5 and 0.1 < turn_rad < 1.0, (travel_mm, turn_rad)
    assert np.all(np.isfinite(q_plugin))
    assert_close(q_plugin, q_python, rtol=1e-9)
    assert_close(d_plugin.qvel, d_python.qvel, rtol=1e-9)


def test_rollout_two_threads_is_bit_identical_to_sequential(model):
    nbatch, nstep = 4, 200
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    control_spec = mujoco.mjtState.mjSTATE_MOCAP_POS | mujoco.mjtState.mjSTATE_MOCAP_QUAT
    pos, quat = tip_path(nstep, model.opt.timestep)
    control = np.concatenate([pos.reshape(nstep, -1), quat.reshape(nstep, -1)], axis=1)
    control = np.broadcast_to(control, (nbatch, *control.shape)).copy()

    rng = np.random.default_rng(2)
    data = mujoco.MjData(model)
    initial = np.empty((nbatch, mujoco.mj_stateSize(model, spec)))
    for b in range(nbatch):
        mujoco.mj_resetData(model, data)
        randomise(model, data, rng)
        data.qpos[:3] *= 0.3
        mujoco.mj_getState(model, data, initial[b], spec)

    threads = [mujoco.MjData(model) for _ in range(2)]
    state, _ = mujoco.rollout.rollout(model, threads, initial, control, control_spec=control_spec)

    expected = np.empty_like(state)
    for b in range(nbatch):
        mujoco.mj_setState(model, data, initial[b], spec)
        for k in range(nstep):
            mujoco.mj_setState(model, data, control[b, k], control_spec)
            mujoco.mj_step(model, data)
            mujoco.mj_getState(model, data, expected[b, k], spec)
    assert np.all(np.isfinite(state))
    np.testing.assert_array_equal(state, expected)


@pytest.mark.parametrize("persistent", [False, True])
def test_batch_two_threads_is_bit_identical_to_sequential(model, persistent):
    """mujoco.batch shares plugin_data across simulations unless persistent: kept read-only."""
    nbatch, nstep = 4, 200
    control_spec = mujoco.mjtState.mjSTATE_MOCAP_POS | mujoco.mjtState.mjSTATE_MOCAP_QUAT
    pos, quat = tip_path(nstep, model.opt.timestep)
    control = np.concatenate([pos.reshape(nstep, -1), quat.reshape(nstep, -1)], axis=1)
    control = np.broadcast_to(control, (nbatch, *control.shape)).copy()
    rng = np.random.default_rng(4)
    data = mujoco.MjData(model)
    starts = []
    for _ in range(nbatch):
        randomise(model, data, rng)
        starts.append(
            (
                0.3 * data.qpos[:3],
                data.qpos[3:].copy(),
                data.mocap_pos.copy(),
                data.mocap_quat.copy(),
            )
        )

    batch = mujoco.batch.Batch(model, nsim=nbatch, nthread=2, persistent=persistent)
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    qpos, mocap_pos, mocap_quat = (batch.bind(f) for f in ("qpos", "mocap_pos", "mocap_quat"))
    for b, (slide, ball, mpos, mquat) in enumerate(starts):
        qpos[b, :3], qpos[b, 3:], mocap_pos[b], mocap_quat[b] = slide, ball, mpos, mquat
    got = batch.rollout(nstep, control, control_spec=control_spec, record=("qpos",))["qpos"]

    expected = np.empty_like(got)
    for b, (slide, ball, mpos, mquat) in enumerate(starts):
        mujoco.mj_resetData(model, data)
        data.qpos[:3], data.qpos[3:] = slide, ball
        data.mocap_pos[:], data.mocap_quat[:] = mpos, mquat
        for k in range(nstep):
            mujoco.mj_setState(model, data, control[b, k], control_spec)
            mujoco.mj_step(model, data)
            expected[b, k] = data.qpos
    np.testing.assert_array_equal(got, expected)


def test_copied_data_steps_identically(model):
    data = mujoco.MjData(model)
    randomise(model, data, np.random.default_rng(3))
    twin = copy.copy(data)
    del data  # the twin owns its own plugin data
    again = copy.copy(twin)
    for d in (twin, again):
        mujoco.mj_step(model, d, nstep=20)
    np.testing.assert_array_equal(twin.qpos, again.qpos)


def test_missing_site_is_named():
    spec = build_spec(with_plugin=False)
    add_magnet_plugin(spec, ["tip_a", "tip_nope"], MAGNET_SITES)
    with pytest.raises(ValueError, match="site 'tip_nope' named in tip_sites is not in the model"):
        mujoco.MjData(spec.compile())


def test_bad_number_is_named():
    spec = build_spec()
    spec.plugins[0].config = {**spec.plugins[0].config, "tip_remanence_T": "1.3T"}
    message = "'tip_remanence_T' must be a finite number > 0, got '1.3T'"
    with pytest.raises(ValueError, match=message):
        mujoco.MjData(spec.compile())


def test_python_side_validation():
    spec = build_spec(with_plugin=False)
    with pytest.raises(ValueError, match="tip_sites"):
        add_magnet_plugin(spec, [], MAGNET_SITES)
    with pytest.raises(ValueError, match="force_unit_N"):
        add_magnet_plugin(spec, TIP_SITES, MAGNET_SITES, force_unit_N=0.0)


def test_compile_error_is_reported(tmp_path, monkeypatch):
    broken = tmp_path / "broken.c"
    broken.write_text("this is not C;\n")
    monkeypatch.setattr(plugin, "SOURCE_PATH", broken)
    with pytest.raises(MagnetPluginUnavailable, match="cannot build bicast.magnets"):
        plugin._build(tmp_path / "libbroken.so")
    assert not list(tmp_path.glob("*.tmp")) and not (tmp_path / "libbroken.so").exists()


def test_twin_reports_the_same_wrench_with_either_magnetics(tree_phantom):
    """``Twin.magnetic_wrench`` reads the plugin's math with the plugin and the numpy reference
    without it: at the same states (the trap, tips shifted and turned) the reports agree."""
    from bicast_sim.physics.twin import Twin

    fast = Twin(tree_phantom, magnetics_mode="plugin")
    reference = Twin(tree_phantom, magnetics_mode="python")
    pose = fast.start_pose("A")
    for shift, turn in [((0.0, 0.0), 0.0), ((0.4, -0.3), 0.2), ((-0.8, 0.5), -0.5)]:
        tips = fast.trap_tip_positions([pose[0] + shift[0], pose[1] + shift[1], pose[2] + turn])
        for twin in (fast, reference):
            twin.reset(pose, tips_mm=tips)
        a, b = fast.magnetic_wrench(), reference.magnetic_wrench()
        assert abs(b.vertical_force_uN) > 1000.0
        assert_close(a.magnet_force_uN, b.magnet_force_uN)
        assert_close(a.torque_uNmm, b.torque_uNmm)
        assert a.pitch_torque_uNmm == pytest.approx(b.pitch_torque_uNmm, rel=1e-7, abs=1e-6)
