"""The learned baselines (ppo, mao): the observation the study builds is the env's, the shipped
models load and act within their ranges, bad files get one error naming them, and the study runs
them as conditions."""

import sys

import numpy as np
import pytest

from bicast_sim.authority import load_policy
from bicast_sim.authority.context import AuthorityContext
from bicast_sim.authority.learned import MaoSwitch, PPOAuthority
from bicast_sim.authority.observation import (
    WALL_DISTANCE_BOUND_MM,
    shared_control_observation,
)
from bicast_sim.env.navigate import WALL_DISTANCE_BOUND_MM as ENV_BOUND
from bicast_sim.env.shared_control import SharedControlEnv
from bicast_sim.errors import MissingExtraError

pytest.importorskip("stable_baselines3")


@pytest.fixture(scope="module")
def env():
    return SharedControlEnv(task="B", participant=3)


def test_the_mapping_of_the_context_is_the_envs_observation(env):
    """Bit for bit, at reset and along an episode whose α moves (the study's policies get the env's
    inputs from the trial's context)."""
    assert WALL_DISTANCE_BOUND_MM == ENV_BOUND
    obs, _ = env.reset(seed=5)
    goal = env.inner.task.goal_mm
    for k in range(40):
        mapped = shared_control_observation(env.authority_context(), goal)
        assert mapped.keys() == {"intent", "safety", "state"}
        for key, value in mapped.items():
            assert value.dtype == np.float32 and env.observation_space[key].contains(value)
            np.testing.assert_array_equal(value, obs[key], err_msg=f"{key} at step {k}")
        obs, *_ = env.step(np.array([0.9 * (k % 2), 0.45]))


def test_the_goal_comes_from_the_argument_or_the_context_extra():
    context = AuthorityContext(
        time_s=0.0, goal_distance_mm=3.0, robot_pose=np.zeros(3), tips_mm=np.ones((2, 3))
    )
    with pytest.raises(ValueError, match="needs the goal"):
        shared_control_observation(context)
    with pytest.raises(ValueError, match="goal_mm must be two finite"):
        shared_control_observation(context, [1.0, np.nan])
    extra = AuthorityContext(
        time_s=0.0,
        goal_distance_mm=3.0,
        robot_pose=np.zeros(3),
        tips_mm=np.ones((2, 3)),
        extra={"goal_mm": np.array([4.0, 5.0])},
    )
    state = shared_control_observation(extra)["state"]
    assert state[9:11].tolist() == [4.0, 5.0]
    # d_min is unbounded in the context (+inf with no wall in sight), bounded in the observation.
    assert state[11] == WALL_DISTANCE_BOUND_MM


@pytest.mark.parametrize("name, cls", [("ppo", PPOAuthority), ("mao", MaoSwitch)])
def test_the_shipped_models_load_and_act_within_their_range(env, name, cls):
    policy = load_policy(name, goal_mm=env.inner.task.goal_mm)
    assert isinstance(policy, cls) and policy.name == name and policy.path.is_file()
    assert policy.path.stat().st_size < 1_000_000  # shipped small
    env.reset(seed=1)
    policy.reset()
    for _ in range(10):
        alpha = policy.act(env.authority_context())
        assert alpha.shape == (2,) and np.all((alpha >= 0) & (alpha <= 0.9))
        if name == "mao":
            assert set(alpha.tolist()) <= {0.0, 0.9}
        env.step(alpha)
    # Deterministic: the same context gives the same α.
    context = env.authority_context()
    np.testing.assert_array_equal(policy.act(context), policy.act(context))


def _untrained_model(tmp_path, binary=False):
    from stable_baselines3 import PPO

    from bicast_sim.env.wrappers import BinaryAlpha, NormalizedAlpha

    base = SharedControlEnv(task="A")
    env = BinaryAlpha(base) if binary else NormalizedAlpha(base)
    path = tmp_path / ("binary.zip" if binary else "box.zip")
    PPO("MultiInputPolicy", env, n_steps=64, batch_size=64, device="cpu").save(path)
    return path


def test_missing_corrupt_or_mismatched_files_get_one_error_naming_them(tmp_path):
    missing = tmp_path / "nothere.zip"
    with pytest.raises(FileNotFoundError, match=r"nothere\.zip"):
        PPOAuthority(goal_mm=[0, 0], path=missing)
    corrupt = tmp_path / "corrupt.zip"
    corrupt.write_bytes(b"not a zip at all")
    with pytest.raises(ValueError, match=r"corrupt\.zip cannot be read by stable-baselines3"):
        PPOAuthority(goal_mm=[0, 0], path=corrupt)
    # A continuous model is not a switch, and the other way round.
    with pytest.raises(ValueError, match=r"box\.zip: action space .* not BinaryAlpha"):
        MaoSwitch(goal_mm=[0, 0], path=_untrained_model(tmp_path))
    with pytest.raises(ValueError, match=r"binary\.zip: action space .* not NormalizedAlpha"):
        PPOAuthority(goal_mm=[0, 0], path=_untrained_model(tmp_path, binary=True))


def test_without_stable_baselines3_the_error_names_the_extra(monkeypatch, tmp_path):
    path = tmp_path / "any.zip"
    path.write_bytes(b"")
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import now fails
    with pytest.raises(MissingExtraError, match=r"bicast-sim\[rl\]"):
        PPOAuthority(goal_mm=[0, 0], path=path)


def test_the_study_names_them_and_their_group():
    from bicast_sim.study.benchmark import CONDITIONS, StudyConfig, parse_list

    assert parse_list("learned", CONDITIONS, "condition") == ("ppo", "mao")
    assert parse_list("fixed,learned", CONDITIONS, "condition") == ("fixed", "ppo", "mao")
    assert "ppo" not in parse_list("all", CONDITIONS, "condition")
    StudyConfig(conditions=("ppo", "mao"), tasks=("A",))


@pytest.mark.parametrize("name", ["ppo", "mao"])
def test_each_runs_a_study_trial(name):
    from bicast_sim.study.benchmark import StudyConfig, run_one
    from bicast_sim.study.protocol import TrialSpec

    config = StudyConfig(
        conditions=(name,), tasks=("A",), participants=1, experienced=0, plant="nominal"
    )
    record = run_one(config, TrialSpec(participant=0, condition=name, task="A", order=0, seed=3))
    row, alpha = record["row"], record["log"]["alpha"]
    assert row["condition"] == name and row["failure"] == ""
    assert row["completion_time_s"] < 60
    assert np.all((alpha >= 0) & (alpha <= 0.9))


def test_an_unknown_entry_keeps_its_last_value(tmp_path):
    policy = PPOAuthority(goal_mm=[1.0, 2.0], path=_untrained_model(tmp_path))

    def context(iou):
        return AuthorityContext(
            time_s=0.0,
            goal_distance_mm=3.0,
            robot_pose=np.zeros(3),
            tips_mm=np.ones((2, 3)),
            safety=np.array([iou, 0.5]),
        )

    assert policy.observation(context(np.nan))["safety"][0] == 0.0  # nothing known yet
    assert policy.observation(context(0.7))["safety"][0] == np.float32(0.7)
    assert policy.observation(context(np.nan))["safety"][0] == np.float32(0.7)
    alpha = policy.act(context(np.nan))
    assert np.all(np.isfinite(alpha)) and np.all((alpha >= 0) & (alpha <= 0.9))
    policy.reset()
    assert policy.observation(context(np.nan))["safety"][0] == 0.0
