"""What the learned baselines train on: BinaryAlpha (the Mao-style switch) and MixedSharedControl
(tasks and operators drawn per episode); both pass gymnasium's and stable-baselines3's checkers."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from bicast_sim.env.mixed import MixedSharedControl
from bicast_sim.env.shared_control import SharedControlEnv
from bicast_sim.env.wrappers import BinaryAlpha, NormalizedAlpha


def test_binary_alpha_maps_switches_onto_zero_and_the_bound():
    env = BinaryAlpha(SharedControlEnv(task="A"))
    assert env.action_space.n == 2
    np.testing.assert_array_equal(env.action(np.array([0, 1])), [0.0, 0.9])
    env.reset(seed=0)
    info = env.step(np.array([1, 0]))[-1]
    np.testing.assert_array_equal(info["alpha"], [0.9, 0.0])
    for bad in (np.array([0.5, 1]), np.array([1, 1, 0]), np.array([2, 0])):
        with pytest.raises(ValueError, match="two switches"):
            env.action(bad)
    with pytest.raises(ValueError, match="alpha_high"):
        BinaryAlpha(SharedControlEnv(task="A"), alpha_high=1.2)


def test_the_mix_draws_tasks_and_operators_per_episode_reproducibly():
    env = MixedSharedControl(population_seeds=(0, 1))
    seen = []
    for k in range(12):
        _, info = env.reset(seed=k)
        seen.append((info["task"], info["participant"], info["population_seed"]))
        assert env.current.inner.task.target == info["task"]
    assert {s[0] for s in seen} == {"A", "B", "C"} and len({s[1] for s in seen}) > 2
    assert {s[2] for s in seen} == {0, 1}
    again = MixedSharedControl(population_seeds=(0, 1))
    obs_a, info_a = env.reset(seed=7)
    obs_b, info_b = again.reset(seed=7)
    assert info_a["task"] == info_b["task"] and info_a["participant"] == info_b["participant"]
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
    with pytest.raises(ValueError, match="≥ 1 task"):
        MixedSharedControl(tasks=())


def test_gymnasium_checker_passes_on_the_mix_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(MixedSharedControl(), skip_render_check=True)


# gymnasium's checker wants raw envs (it warns on a wrapper); stable-baselines3's takes the wrapped
# envs that PPO trains on.
@pytest.mark.parametrize(
    "make",
    [
        lambda: BinaryAlpha(SharedControlEnv(task="A")),
        lambda: BinaryAlpha(MixedSharedControl()),
        lambda: NormalizedAlpha(MixedSharedControl()),
    ],
    ids=["binary", "binary-mixed", "normalized-mixed"],
)
def test_sb3_checker_passes_on_the_training_envs_without_warnings(make):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3.check_env(make(), warn=True)
