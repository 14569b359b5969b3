"""One study trial on the real twin: operator, planner, policy, blending, haptics and intent wired."""

import numpy as np
import pytest

from bicast_sim.authority import load_policy
from bicast_sim.env import NavigateEnv
from bicast_sim.operators.fsr import FsrCalibration
from bicast_sim.operators.human import SyntheticOperator
from bicast_sim.operators.population import draw_population
from bicast_sim.study.trial import run_trial


@pytest.fixture(scope="module")
def operator_params():
    return draw_population(8, 2, seed=0)[0]


def _trial(params, condition, seed=1):
    env = NavigateEnv(task="A")
    op = SyntheticOperator(
        params, env.task.route, env.twin.config, env.control_dt_s, trial_index=0, seed=seed
    )
    cal = FsrCalibration((params.grip_baseline_N,) * 2, (params.override_grip_N,) * 2)
    return run_trial(env, op, load_policy(condition), cal, seed=seed)


def test_fixed_authority_trial_reaches_the_target(operator_params):
    result = _trial(operator_params, "fixed")
    log, m = result.log, result.metrics
    assert m.success and m.completion_time_s < 60.0
    np.testing.assert_allclose(log["alpha"], 0.5)
    n = len(log["time_s"])
    assert all(len(v) == n for v in log.values())
    # The blended command drove the robot: its path length matches the logged poses.
    path_cm = np.sum(np.linalg.norm(np.diff(log["robot_pose"][:, :2], axis=0), axis=1)) / 10
    assert m.path_length_cm == pytest.approx(path_cm, rel=0.05)
    assert np.all(np.isnan(log["iou"]))  # the fixed policy does not read the occlusion
    assert result.corrective_effort_mm_s > 0


def test_trials_are_reproducible(operator_params):
    a, b = _trial(operator_params, "manual", seed=4), _trial(operator_params, "manual", seed=4)
    assert np.array_equal(a.log["robot_pose"], b.log["robot_pose"])
    assert a.metrics == b.metrics
    np.testing.assert_allclose(a.log["alpha"], 0.0)


def test_the_oracle_reads_the_occlusion(operator_params):
    from bicast_sim.authority.oracle import OraclePolicy

    env = NavigateEnv(task="A")
    op = SyntheticOperator(
        operator_params, env.task.route, env.twin.config, env.control_dt_s, seed=2
    )
    cal = FsrCalibration(
        (operator_params.grip_baseline_N,) * 2, (operator_params.override_grip_N,) * 2
    )
    result = run_trial(env, op, OraclePolicy(env.task.phantom, env.task.route), cal, seed=2)
    iou = result.log["iou"]
    assert np.all((iou >= 0.0) & (iou <= 1.0))
    assert result.log["alpha"].std() > 0.01  # context-dependent authority


def test_a_policy_gets_its_frames_at_the_size_it_asks_for(operator_params):
    """A frame-reading policy with ``frame_size_px`` gets windows of that size, rendered from the
    trial's twin (the scene changes as the robot moves); one without it, the env's 224-px camera."""

    class Recorder:
        uses_frames, uses_occlusion, window = True, False, 2

        def __init__(self, size):
            self.frame_size_px, self.seen = size, []

        def reset(self):
            self.seen.clear()

        def act(self, context):
            self.seen.append(context.frames.copy())
            return np.array([0.5, 0.5])

    params = operator_params
    for size in (48, None):
        env = NavigateEnv(task="A", antialiasing=False)
        op = SyntheticOperator(
            params, env.task.route, env.twin.config, env.control_dt_s, trial_index=0, seed=1
        )
        cal = FsrCalibration((params.grip_baseline_N,) * 2, (params.override_grip_N,) * 2)
        policy = Recorder(size)
        run_trial(env, op, policy, cal, seed=1)
        side = 224 if size is None else size
        assert all(w.shape == (2, side, side, 3) and w.dtype == np.uint8 for w in policy.seen)
        assert len(policy.seen) > 30
        assert not np.array_equal(policy.seen[0][-1], policy.seen[-1][-1])  # the robot moved
