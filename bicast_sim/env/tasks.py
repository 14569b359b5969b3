"""Tasks of the navigation environment: which phantom, which target, where the goal is.

The paper's three tasks are the targets A, B, C of one phantom (``envs/vascular_tree.toml``); they
can also be named 1/2/3 or easy/medium/hard. With another phantom file, the task names one of that
file's targets.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bicast_sim.errors import BicastError
from bicast_sim.phantom import Phantom, Route
from bicast_sim.physics.config import TwinConfig
from bicast_sim.resources import data_path

DEFAULT_PHANTOM = "vascular_tree.toml"
TASK_ALIASES = {"1": "A", "2": "B", "3": "C", "easy": "A", "medium": "B", "hard": "C"}
# The robot's centre counts as arrived within this distance of the goal point (mm).
SUCCESS_TOLERANCE_MM = 0.75
# A target node closes its channel with a round end: the goal point for the robot's centre lies this
# far plus half a body length before it along the route (mm).
GOAL_SETBACK_MM = 0.5


class UnknownTaskError(BicastError, ValueError):
    """The task names no target of the phantom."""


@dataclass(frozen=True)
class Task:
    """A resolved task: phantom, target label, route and goal point (mm)."""

    phantom: Phantom
    target: str
    route: Route
    goal_mm: np.ndarray
    goal_arclength_mm: float

    @property
    def name(self) -> str:
        return f"{self.phantom.spec.name}:{self.target}"


# Phantoms built in this process, by file (resolved path, size, modification time): a study loads the
# same file for every trial, and building its lumen, edges and routes again cost ~3 % of a trial. A
# Phantom never changes once built (its cached geometry only fills in), so trials share one.
_LOADED: dict[tuple[str, int, int], Phantom] = {}


def load_phantom(phantom: str | Path | Phantom | None) -> Phantom:
    """The phantom named by a file path (None: the default vascular tree), or ``phantom`` itself."""
    if isinstance(phantom, Phantom):
        return phantom
    path = Path(data_path("envs", DEFAULT_PHANTOM) if phantom is None else phantom)
    try:
        stat = path.stat()
    except OSError:
        return Phantom.from_file(path)  # its own error names the file
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
    if key not in _LOADED:
        _LOADED[key] = Phantom.from_file(path)
    return _LOADED[key]


class WorkspaceError(BicastError, ValueError):
    """A task's route takes the tips beyond the manipulators' travel."""


def resolve_task(
    task: str,
    phantom: str | Path | Phantom | None = None,
    robot_length_mm: float = 4.0,
    config: TwinConfig | None = None,
) -> Task:
    """The task ``task`` ("A", "2", "hard", or any target label of a custom phantom file).

    The route is checked against the manipulators' workspace of ``config`` (default
    ``TwinConfig()``): a route the tips cannot follow is a ``WorkspaceError`` here, before any
    model is built or file written."""
    ph = load_phantom(phantom)
    if not isinstance(task, str):
        raise UnknownTaskError(f"task must be a string such as 'A', '2' or 'hard', got {task!r}")
    label = (
        task
        if task in ph.spec.targets
        else TASK_ALIASES.get(task.strip().lower(), task.strip().upper())
    )
    if label not in ph.spec.targets:
        aliases = sorted(k for k, v in TASK_ALIASES.items() if v in ph.spec.targets)
        raise UnknownTaskError(
            f"unknown task {task!r} for phantom {ph.spec.name!r}: its targets are "
            f"{sorted(ph.spec.targets)}" + (f" (also {aliases})" if aliases else "")
        )
    route = ph.route(label)
    s_goal = route.length_mm - 0.5 * robot_length_mm - GOAL_SETBACK_MM
    if s_goal <= robot_length_mm:
        raise UnknownTaskError(
            f"target {label!r} of {ph.spec.name!r} is too close to the start for a {robot_length_mm} mm robot"
        )
    result = Task(
        phantom=ph,
        target=label,
        route=route,
        goal_mm=route.point_at(s_goal),
        goal_arclength_mm=float(s_goal),
    )
    check_workspace(result, config or TwinConfig())
    return result


def check_workspace(task: Task, config: TwinConfig) -> None:
    """Every robot pose along the route, from the start pose (tail 0.5 mm inside the entrance) to
    the goal, must have both tips (``magnet_offset_mm + axial_offset_mm`` ahead of and behind the
    centre, along the route) within the stages' ±travel/2 of the centre of travel, which is the
    middle of the phantom (``physics.model.tip_home_positions``); sampled every 0.25 mm."""
    xmin, ymin, xmax, ymax = task.phantom.bounds_mm
    home = np.array([0.5 * (xmin + xmax), 0.5 * (ymin + ymax)])
    half_travel = 0.5 * config.manipulator.travel_mm
    reach = config.robot.magnet_offset_mm + config.tips.axial_offset_mm
    s_start = 0.5 * config.robot.length_mm + 0.5
    s = np.linspace(s_start, task.goal_arclength_mm, max(2, int(task.route.length_mm / 0.25)))
    centres = np.array([task.route.point_at(v) for v in s])
    tangents = np.array([task.route.tangent_at(v) for v in s])
    tips = np.concatenate([centres + reach * tangents, centres - reach * tangents])
    excess = np.abs(tips - home) - half_travel
    if excess.max() > 1e-9:
        i, axis = np.unravel_index(np.argmax(excess), excess.shape)
        raise WorkspaceError(
            f"{task.phantom.spec.source}: targets.{task.target}: the route leaves the manipulators' "
            f"workspace: a tip would be at {'xy'[axis]} = {tips[i, axis]:.1f} mm, "
            f"{half_travel + excess[i, axis]:.1f} mm from the centre of travel "
            f"({home[axis]:.1f} mm; the stages reach ±{half_travel:g} mm); make the phantom smaller"
        )
