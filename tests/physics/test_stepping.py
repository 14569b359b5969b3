"""Step refinement and the control period, from the documented rules (RefinementConfig, Twin.step),
with the expected numbers worked out by hand here, not read back from the config.

Documented rules: base step 1 ms; while the robot touches a side wall, 0.5 ms substeps (2 per step);
while any point of it is predicted to move faster than 10 mm/s (the speed at the end of the next
step, v + a·dt, the spin counted at the 2 mm half-length) or it hangs more than 0.01 mm below the
lid, 0.125 ms substeps (8 per step); otherwise no refinement. The contacts' time constant shrinks with
the substep. A 30 Hz control step is 33 physics steps of 1 ms (round(33.3)).
"""

import inspect

import mujoco
import numpy as np
import pytest

from bicast_sim.physics.manoeuvres import follow_route
from bicast_sim.physics.twin import Twin

BASE_DT_S = 1e-3
WALL_SUBSTEPS = 2  # 1 ms / 0.5 ms
FAST_SUBSTEPS = 8  # 1 ms / 0.125 ms
FAST_SPEED_MM_S = 10.0
OFF_LID_MM = 0.01
HALF_LENGTH_MM = 2.0


@pytest.fixture
def twin(straight_phantom):
    twin = Twin(straight_phantom)
    twin.reset([0.0, 0.0, 0.0])
    return twin


@pytest.fixture
def python_loop_twin(straight_phantom):
    """A twin stepping with the Python loop, whose ``_steps`` calls a spy can watch (the compiled
    loop equals it bit for bit: test_compiled_loop_equals_the_python_loop)."""
    twin = Twin(straight_phantom, compiled_stepping=False)
    twin.reset([0.0, 0.0, 0.0])
    return twin


def _set_motion(twin, velocity, acceleration=(0.0, 0.0, 0.0, 0.0)):
    """Robot (x, y, z, yaw) velocity and last acceleration as the refinement reads them."""
    dofs = slice(twin._dof_first, twin._dof_first + 4)
    twin.data.qvel[dofs] = velocity
    twin.data.qacc[dofs] = acceleration


@pytest.mark.parametrize(
    "velocity, acceleration, expected",
    [
        ((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), 1),
        ((9.5, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), 1),
        ((10.5, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), FAST_SUBSTEPS),
        ((6.0, 6.0, 6.0, 0.0), (0.0, 0.0, 0.0, 0.0), FAST_SUBSTEPS),  # |v| = 10.4 mm/s
        ((0.0, 0.0, 0.0, 4.9), (0.0, 0.0, 0.0, 0.0), 1),  # 4.9 rad/s × 2 mm = 9.8 mm/s
        ((0.0, 0.0, 0.0, 5.1), (0.0, 0.0, 0.0, 0.0), FAST_SUBSTEPS),  # 10.2 mm/s
        ((6.0, 0.0, 0.0, 2.1), (0.0, 0.0, 0.0, 0.0), FAST_SUBSTEPS),  # 6 + 4.2 mm/s
        ((6.0, 0.0, 0.0, 1.9), (0.0, 0.0, 0.0, 0.0), 1),  # 6 + 3.8 mm/s
        # Predicted: at rest now, but 5000 mm/s² for the next 1 ms gives 5 mm/s (slow), 12000 12.
        ((0.0, 0.0, 0.0, 0.0), (5000.0, 0.0, 0.0, 0.0), 1),
        ((0.0, 0.0, 0.0, 0.0), (12000.0, 0.0, 0.0, 0.0), FAST_SUBSTEPS),
        ((8.0, 0.0, 0.0, 0.0), (-7000.0, 0.0, 0.0, 0.0), 1),
    ],
)
def test_speed_rule(twin, velocity, acceleration, expected):
    _set_motion(twin, velocity, acceleration)
    assert twin._substeps_needed() == expected


@pytest.mark.parametrize("gap_mm, expected", [(0.009, 1), (0.011, FAST_SUBSTEPS)])
def test_off_lid_rule(twin, gap_mm, expected):
    twin.data.qpos[twin.qpos_adr["z"]] = -gap_mm
    _set_motion(twin, (0.0, 0.0, 0.0, 0.0))
    assert twin._substeps_needed() == expected


def test_wall_contact_rule(twin):
    # Touching the side wall of the 3.5 mm channel (robot radius 0.6 mm: wall at y = 1.15 mm).
    twin.reset([0.0, 1.16, 0.0])  # 0.01 mm into the wall
    mujoco.mj_forward(twin.model, twin.data)
    assert twin.wall_contacts() > 0
    _set_motion(twin, (0.0, 0.0, 0.0, 0.0))
    assert twin._substeps_needed() == WALL_SUBSTEPS
    # A fast robot at the wall takes the finer of the two.
    _set_motion(twin, (0.0, 11.0, 0.0, 0.0))
    assert twin._substeps_needed() == FAST_SUBSTEPS
    twin.reset([0.0, 1.0, 0.0])
    _set_motion(twin, (0.0, 0.0, 0.0, 0.0))
    assert twin.wall_contacts() == 0 and twin._substeps_needed() == 1


def test_refined_steps_shorten_step_and_contact_time_constant_alike(twin):
    """Each substep runs at dt/n with every contact's solref time constant /n (two substeps of the
    documented 2 ms = 2·dt constant), and both come back afterwards; simulated time is unchanged."""
    seen = []
    original = twin._steps

    def spy(start, delta, first, k, substeps=1):
        seen.append((k, substeps, twin.model.opt.timestep, twin.model.geom_solref[:, 0].copy()))
        original(start, delta, first, k, substeps)

    twin._steps = spy
    solref = twin.model.geom_solref[:, 0].copy()
    np.testing.assert_allclose(solref[twin.lid_geom], 2 * BASE_DT_S)  # ContactConfig: 2 steps
    t0 = twin.time_s
    tips = twin.tips_mm()
    twin._refined_steps(tips, np.zeros_like(tips), 0, 3, FAST_SUBSTEPS)
    ((k, substeps, dt, during),) = seen
    assert (k, substeps) == (3, FAST_SUBSTEPS) and dt == pytest.approx(BASE_DT_S / FAST_SUBSTEPS)
    np.testing.assert_allclose(during, solref / FAST_SUBSTEPS)
    assert twin.model.opt.timestep == BASE_DT_S
    np.testing.assert_array_equal(twin.model.geom_solref[:, 0], solref)
    assert twin.time_s - t0 == pytest.approx(3 * BASE_DT_S, abs=1e-12)


def test_snap_is_integrated_with_fine_substeps(straight_phantom):
    """A robot released 0.05 mm below the lid (off the lid: a snap starts) is stepped at 0.125 ms."""
    twin = Twin(straight_phantom, compiled_stepping=False)
    twin.reset([0.0, 0.0, 0.0])
    twin.data.qpos[twin.qpos_adr["z"]] = -0.05
    seen = []
    original = twin._steps
    twin._steps = lambda *args: (seen.append(twin.model.opt.timestep), original(*args))
    twin.hold(0.004)
    assert seen[0] == pytest.approx(BASE_DT_S / FAST_SUBSTEPS)


def test_control_period_is_33_steps_of_1ms(twin):
    """A 30 Hz control step (1/30 s) runs round(33.3) = 33 physics steps: 33 ms of simulated time,
    and the tips move at the commanded speed for exactly that time."""
    assert twin.timestep_s == BASE_DT_S
    v = np.zeros((2, 4))
    v[:, 0] = 1.5  # mm/s
    t0, tips0 = twin.time_s, twin.tips_mm()
    for _ in range(3):
        twin.step(v, 1.0 / 30.0)
    assert twin.time_s - t0 == pytest.approx(3 * 0.033, abs=1e-12)
    np.testing.assert_allclose(twin.tips_mm()[:, 0] - tips0[:, 0], 1.5 * 3 * 0.033, atol=1e-12)
    # The manoeuvres (and so the golden trajectories) run at the 30 Hz control rate.
    default = inspect.signature(follow_route).parameters["control_dt_s"].default
    assert default == pytest.approx(1.0 / 30.0)


@pytest.mark.parametrize("speed_mm_s, steps_per_decision", [(5.0, 1), (1.0, 2)])
def test_tips_move_every_step_and_the_rules_are_rechecked_often(
    python_loop_twin, speed_mm_s, steps_per_decision
):
    """Twin.advance moves the tips before every physics step to where their straight path has them
    at its end (no tip sits still for part of the interval), re-decides friction and refinement at
    least every 2 steps (every step for tips faster than 2.5 µm a step: 5 mm/s), and ends the
    command exactly at its end point."""
    twin = python_loop_twin
    twin.hold(0.2)  # settled on the lid: no refinement
    placed, decisions = [], []
    original_step, original_rule = mujoco.mj_step, twin._substeps_needed

    def step(m, d, *rest):
        placed.append(d.mocap_pos[twin.tip_mocap].copy())
        original_step(m, d, *rest)

    twin._substeps_needed = lambda: (decisions.append(len(placed)), original_rule())[1]
    start = twin.tips_mm()
    v = np.zeros((2, 4))
    v[:, 0] = speed_mm_s
    mujoco.mj_step = step
    try:
        twin.step(v, 0.02)  # 20 steps
    finally:
        mujoco.mj_step = original_step
    assert len(placed) == 20
    assert decisions == list(range(0, 20, steps_per_decision))
    expected_x = start[None, :, 0] + speed_mm_s * BASE_DT_S * np.arange(1, 21)[:, None]
    np.testing.assert_allclose(np.array(placed)[:, :, 0], expected_x, atol=1e-12)
    np.testing.assert_allclose(
        twin.data.mocap_pos[twin.tip_mocap][:, 0], start[:, 0] + 0.02 * v[:, 0]
    )


def test_tips_hold_through_the_substeps_of_a_refined_step(python_loop_twin):
    """Refined at a wall, each 1 ms step's substeps see the tips where they are at the step's end;
    they advance from step to step."""
    twin = python_loop_twin
    twin.reset([0.0, 1.16, 0.0])  # 0.01 mm into the wall
    placed, original_step = [], mujoco.mj_step
    mujoco.mj_step = lambda m, d, *rest: (
        placed.append((m.opt.timestep, d.mocap_pos[twin.tip_mocap, 0].copy())),
        original_step(m, d, *rest),
    )
    start = twin.tips_mm()
    v = np.zeros((2, 4))
    v[:, 0] = 1.0  # mm/s
    try:
        twin.step(v, 0.002)  # 2 steps
    finally:
        mujoco.mj_step = original_step
    dts = np.array([dt for dt, _ in placed])
    assert len(dts) > 2 and dts.max() < BASE_DT_S  # refined: more calls than steps
    assert dts.sum() == pytest.approx(2 * BASE_DT_S, abs=1e-15)
    step_of_call = np.floor(np.cumsum(dts) / BASE_DT_S - 1e-9).astype(int)  # 0 or 1
    expected = start[None, :, 0] + 1.0 * BASE_DT_S * (step_of_call + 1)[:, None]
    np.testing.assert_allclose(np.array([x for _, x in placed]), expected, atol=1e-12)
    assert set(step_of_call) == {0, 1}


def _replay_route_c(first, second, same, max_time_s):
    """Step both twins along the route follower's tip path on route C (recorded on ``first``, then
    both reset to the start), calling ``same(first, second)`` after every 30 Hz control step."""
    from bicast_sim.physics.manoeuvres import move_tips_to

    first.reset(first.start_pose("C"))
    tips = np.asarray(follow_route(first, "C", max_time_s=max_time_s).tips_mm)
    for twin in (first, second):
        twin.reset(twin.start_pose("C"))
    for target in tips[1:]:
        for twin in (first, second):
            move_tips_to(twin, target, 1.0 / 30.0)
        same(first, second)


@pytest.mark.parametrize("kinetic_friction", [None, 0.2])
def test_compiled_loop_equals_the_python_loop(tree_phantom, straight_phantom, kinetic_friction):
    """stepper.c is the Python loop of Twin.advance in C: along route C, against a side wall (2-fold
    refinement) and through a snap (off the lid: 8-fold), with and without the stick/slip friction
    switch, both loops leave the same state bit for bit after every control step."""
    from bicast_sim.physics.config import ContactConfig, TwinConfig

    config = TwinConfig(contact=ContactConfig(friction=0.26, kinetic_friction=kinetic_friction))

    def pair(phantom):
        compiled = Twin(phantom, config)
        python = Twin(phantom, config, compiled_stepping=False)
        assert compiled.compiled_stepping and not python.compiled_stepping
        refined = []
        original = python._refined_steps
        python._refined_steps = lambda *args: (refined.append(args[-1]), original(*args))
        return compiled, python, refined

    def same(compiled, python):
        for name in ("qpos", "qvel", "qacc", "mocap_pos", "time"):
            np.testing.assert_array_equal(getattr(compiled.data, name), getattr(python.data, name))
        np.testing.assert_array_equal(compiled.model.geom_friction, python.model.geom_friction)
        np.testing.assert_array_equal(compiled.model.geom_solref, python.model.geom_solref)
        assert compiled.model.opt.timestep == python.model.opt.timestep == BASE_DT_S

    compiled, python, refined = pair(tree_phantom)
    _replay_route_c(compiled, python, same, max_time_s=3.0)

    compiled, python, refined = pair(straight_phantom)
    v = np.zeros((2, 4))
    v[:, 1] = 2.0  # mm/s towards the wall at y = 1.15 mm
    for twin in (compiled, python):
        twin.reset([0.0, 1.16, 0.0])  # 0.01 mm into the wall
        for _ in range(6):
            twin.step(v, 1.0 / 30.0)
    same(compiled, python)
    assert WALL_SUBSTEPS in refined  # it touched the wall
    for twin in (compiled, python):
        twin.data.qpos[twin.qpos_adr["z"]] = -0.05  # released below the lid: a snap
        twin.hold(0.01)
    same(compiled, python)
    assert FAST_SUBSTEPS in refined


def test_a_deep_copied_twin_steps_its_own_copy(straight_phantom):
    """The compiled loop reads the model's and data's addresses at each call: a deep copy of a twin
    steps its own data (as the original would), and leaves the original's alone."""
    import copy

    twin = Twin(straight_phantom)
    twin.reset([0.0, 0.0, 0.0])
    twin.hold(0.05)
    clone = copy.deepcopy(twin)
    before = twin.data.qpos.copy()
    v = np.zeros((2, 4))
    v[:, 0] = 2.0
    for _ in range(5):
        clone.step(v, 1.0 / 30.0)
    np.testing.assert_array_equal(twin.data.qpos, before)  # the original did not move
    assert clone.robot_pose()[0] > before[twin.qpos_adr["x"]] + 0.1
    for _ in range(5):
        twin.step(v, 1.0 / 30.0)
    np.testing.assert_array_equal(twin.data.qpos, clone.data.qpos)
    assert clone.magnetic_wrench().vertical_force_uN == twin.magnetic_wrench().vertical_force_uN


def test_compiled_loop_equals_the_python_loop_in_the_free_model(straight_phantom):
    """The 6-dof check model (slides and a ball joint: three angular dofs in the speed rule) steps
    bit for bit alike in both loops, along the channel and into a wall."""
    compiled = Twin(straight_phantom, kind="free")
    python = Twin(straight_phantom, kind="free", compiled_stepping=False)
    assert compiled.compiled_stepping and compiled._ndof == 6
    v = np.zeros((2, 4))
    v[:, 0], v[:, 1] = 2.0, 1.0  # mm/s along and across the channel
    for twin in (compiled, python):
        twin.reset([0.0, 1.0, 0.2])
        for _ in range(8):
            twin.step(v, 1.0 / 30.0)
    for name in ("qpos", "qvel", "qacc", "mocap_pos", "time"):
        np.testing.assert_array_equal(getattr(compiled.data, name), getattr(python.data, name))
    assert compiled.data.time > 0.25


def _without_sleep(twin):
    """The same twin with MuJoCo's sleep flag off: every step places every static geom again."""
    twin.model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    mujoco.mj_resetData(twin.model, twin.data)
    return twin


def test_static_geom_poses_are_computed_once(straight_phantom):
    """The wall boxes' poses are not recomputed at each step (the asleep anchor keeps MuJoCo's sleep
    filter on): a pose written into data.geom_xpos of a wall survives mj_step, while without the
    sleep flag mj_step puts it back. The robot itself never sleeps, even held still for 0.5 s."""
    from bicast_sim.physics.model import STATIC_POSE_ANCHOR

    twin = Twin(straight_phantom)
    twin.reset([0.0, 0.0, 0.0])
    m, d = twin.model, twin.data
    anchor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, STATIC_POSE_ANCHOR)
    robot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot")
    wall = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "wall_0")
    assert d.body_awake[anchor] == mujoco.mjtSleepState.mjS_ASLEEP
    assert d.nbody_awake == m.nbody - 1
    placed = d.geom_xpos[wall].copy()
    assert np.linalg.norm(placed) > 0  # computed at reset
    d.geom_xpos[wall] = placed + 123.0
    mujoco.mj_step(m, d)
    np.testing.assert_array_equal(d.geom_xpos[wall], placed + 123.0)
    twin.hold(0.5)
    assert d.body_awake[robot] == mujoco.mjtSleepState.mjS_AWAKE
    assert d.body_awake[anchor] == mujoco.mjtSleepState.mjS_ASLEEP

    plain = _without_sleep(Twin(straight_phantom))
    plain.reset([0.0, 0.0, 0.0])
    plain.data.geom_xpos[wall] += 123.0
    mujoco.mj_step(plain.model, plain.data)
    np.testing.assert_array_equal(plain.data.geom_xpos[wall], placed)


def test_skipping_static_poses_changes_nothing(tree_phantom, straight_phantom):
    """Along route C and pushed against a side wall, the twin with the static-pose skip and the same
    twin with MuJoCo's sleep flag off leave the same state bit for bit after every control step."""

    def same(a, b):
        for name in ("qpos", "qvel", "qacc", "mocap_pos", "time", "geom_xpos"):
            np.testing.assert_array_equal(getattr(a.data, name), getattr(b.data, name))

    skipping, plain = Twin(tree_phantom), _without_sleep(Twin(tree_phantom))
    _replay_route_c(skipping, plain, same, max_time_s=4.0)
    assert skipping.data.time > 3.5

    skipping, plain = Twin(straight_phantom), _without_sleep(Twin(straight_phantom))
    v = np.zeros((2, 4))
    v[:, 1] = 2.0  # mm/s towards the wall at y = 1.15 mm
    for twin in (skipping, plain):
        twin.reset([0.0, 1.16, 0.0])  # 0.01 mm into the wall
    for _ in range(6):
        for twin in (skipping, plain):
            twin.step(v, 1.0 / 30.0)
        same(skipping, plain)
        assert skipping.wall_clearance_mm() < 1e-3  # held against the wall


def test_a_steadily_dragged_robot_moves_without_step_ripple(straight_phantom):
    """Tips dragged at 1 mm/s along a straight channel: once sliding steadily, the robot's velocity
    sampled after every physics step stays at the tips' speed (relative SD < 1 %). With the tips
    moved in 2-step chunks (before round 2's last session) it rippled with a relative SD of 15 %
    (±20 %) at 500 Hz."""
    twin = Twin(straight_phantom, compiled_stepping=False)
    twin.reset([-2.0, 0.0, 0.0])
    twin.hold(0.2)
    v = np.zeros((2, 4))
    v[:, 0] = 1.0  # mm/s
    for _ in range(30):  # reach steady sliding
        twin.step(v, 1.0 / 30.0)
    speeds, original_step = [], mujoco.mj_step

    def step(m, d, *rest):
        for _ in range(rest[0] if rest else 1):
            original_step(m, d)
            speeds.append(d.qvel[twin._dof_first])

    mujoco.mj_step = step
    try:
        for _ in range(15):
            twin.step(v, 1.0 / 30.0)
    finally:
        mujoco.mj_step = original_step
    speeds = np.array(speeds)
    assert len(speeds) == 15 * 33
    assert speeds.mean() == pytest.approx(1.0, rel=0.01)
    assert speeds.std() / speeds.mean() < 0.01
