"""``SharedControl-v1`` over a mix of tasks and operators, for training authority policies that
should not fit one task or one synthetic operator."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

from bicast_sim.env.shared_control import SharedControlEnv
from bicast_sim.env.shared_rewards import SharedControlReward


class MixedSharedControl(gym.Env):
    """Each ``reset`` draws a task from ``tasks`` and an operator (participant index in
    ``[0, participants)`` of the population drawn from one of ``population_seeds``), uniformly
    from the env's own seeded generator, and runs that ``SharedControlEnv`` episode (each
    combination built once and kept: ~0.15 s and a few MB each).

    Spaces, reward, ``info`` and episode end are ``SharedControlEnv``'s (all the tasks of one
    phantom share its observation bounds; a mix whose spaces differ is refused). ``info`` also
    gives ``task``, ``participant`` and ``population_seed`` of the episode.

    The study draws its population from the study seed (``benchmark --seed``): train on other
    ``population_seeds`` than the study's so its operators are held out.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012

    def __init__(
        self,
        tasks: tuple[str, ...] = ("A", "B", "C"),
        participants: int = 8,
        experienced: int = 2,
        population_seeds: tuple[int, ...] = (0,),
        phantom: str | Path | None = None,
        time_limit_s: float = 60.0,
        reward: SharedControlReward | dict | None = None,
        render_mode: str | None = None,
    ):
        tasks, population_seeds = tuple(tasks), tuple(int(s) for s in population_seeds)
        if not tasks or not population_seeds or participants < 1:
            raise ValueError(
                "MixedSharedControl needs ≥ 1 task, ≥ 1 population seed and ≥ 1 participant, got "
                f"{tasks!r}, {population_seeds!r}, {participants!r}"
            )
        self.tasks, self.population_seeds = tasks, population_seeds
        self.participants = int(participants)
        self._kwargs = {
            "participants": self.participants,
            "experienced": experienced,
            "phantom": phantom,
            "time_limit_s": time_limit_s,
            "reward": reward,
            "render_mode": render_mode,
        }
        self._envs: dict[tuple[str, int, int], SharedControlEnv] = {}
        first = self._env(tasks[0], 0, population_seeds[0])
        for task in tasks[1:]:
            if self._env(task, 0, population_seeds[0]).observation_space != first.observation_space:
                raise ValueError(f"tasks {tasks!r} have different observation spaces")
        self.observation_space, self.action_space = first.observation_space, first.action_space
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": first.metadata["render_fps"]}
        self.current = first
        self.episode = ("", 0, 0)

    def _env(self, task: str, participant: int, population_seed: int) -> SharedControlEnv:
        key = (task, participant, population_seed)
        if key not in self._envs:
            self._envs[key] = SharedControlEnv(
                task=task, participant=participant, population_seed=population_seed, **self._kwargs
            )
        return self._envs[key]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        self.episode = (
            self.tasks[int(rng.integers(len(self.tasks)))],
            int(rng.integers(self.participants)),
            self.population_seeds[int(rng.integers(len(self.population_seeds)))],
        )
        self.current = self._env(*self.episode)
        obs, info = self.current.reset(seed=int(rng.integers(2**62)), options=options)
        return obs, self._info(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.current.step(action)
        return obs, reward, terminated, truncated, self._info(info)

    def _info(self, info: dict) -> dict:
        task, participant, population_seed = self.episode
        return {
            **info,
            "task": task,
            "participant": participant,
            "population_seed": population_seed,
        }

    def authority_context(self, frames=None):
        """The current episode's ``SharedControlEnv.authority_context``."""
        return self.current.authority_context(frames)

    def render(self):
        return self.current.render()

    def close(self):
        for env in self._envs.values():
            env.close()
