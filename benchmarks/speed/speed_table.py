"""The simulator's speed, layer by layer, side by side in one run (issue #15's table).

    MUJOCO_GL=egl python benchmarks/speed/speed_table.py                  # 3 repeats, both trials
    MUJOCO_GL=egl python benchmarks/speed/speed_table.py --steps 10000 --repeats 5 --no-bicast

Layers, on the default vascular tree at the model's 1 ms step, one process, one core each:

- bare ``mj_step`` (the model without the magnet plugin) with MuJoCo's defaults (every static wall
  box placed again at every step: the reference of the ratios, as in issue #15's table), the same
  with the model's static-pose skip (``physics.model._skip_static_poses``, which all the other rows
  use), and ``mj_step`` with the plugin (all with the robot resting on the lid);
- ``mj_step`` with the plugin along route C: ``mujoco.rollout`` of the same tip path as ``Twin.step``
  (the tips moved every physics step, no refinement, no friction switch): what MuJoCo alone costs for
  this motion, the physics limit of the ``Twin.step`` row;
- ``Twin.step`` at 30 Hz, replaying the tip path the route follower recorded along route C;
- ``NavigateEnv.step`` (state observations) under the follower's commands, with the magnetic
  wrench in ``info`` (the default) and without it (``magnetic_info=False``, as the trials run);
- ``run_trial`` of the study (``benchmark.run_one``): participant 0, task C, conditions fixed and
  (unless ``--no-bicast``) bicast, the shipped network rendering its policy frames, with the study's
  default settings (``StudyConfig``: its plant and perception modes).

Rates are physics steps per second (simulated time / wall time / timestep), their ratio to bare
``mj_step`` in the same run, and real-time factors. The step loops run ``--repeats`` times,
interleaved, and report their medians; each trial runs once after a warm-up trial of the same kind.
The ratios are what to compare across machines: on a shared machine the absolute numbers drift with
the load, which the JSON records (1-minute load average before and after). Writes
benchmarks/results/speed_table.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import mujoco.rollout
import numpy as np

from bicast_sim.env import NavigateEnv
from bicast_sim.physics.manoeuvres import follow_route, move_tips_to
from bicast_sim.physics.twin import Twin
from bicast_sim.study.benchmark import StudyConfig, run_one
from bicast_sim.study.protocol import study_trials

TASK = "C"
REFERENCE = "bare mj_step (no magnets)"
ROUTE_LIMIT = "mj_step with the plugin along route C (mujoco.rollout, no refinement)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="physics steps per loop")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-bicast", action="store_true", help="skip the bicast trial")
    parser.add_argument("--out", default="benchmarks/results/speed_table.json")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]

    env = NavigateEnv(task=TASK, start_noise=False)
    lean = NavigateEnv(task=TASK, start_noise=False, magnetic_info=False)  # as the trials run it
    phantom = env.task.phantom
    plugin = Twin(phantom, magnetics_mode="plugin")
    bare = Twin(phantom, magnetics_mode="python")  # its model has no plugin: mj_step is bare
    dt = plugin.timestep_s
    control_steps = round(1 / 30 / dt)
    control_dt = control_steps * dt

    # The follower's path along route C, recorded once (untimed); the loops replay it.
    plugin.reset(plugin.start_pose(env.task.target))
    record = follow_route(plugin, env.task.target, max_time_s=args.steps * dt + 1.0)
    route_tips = np.asarray(record.tips_mm)
    actions = np.asarray(record.actions())
    n_control = max(1, args.steps // control_steps)

    def reset(twin: Twin) -> None:
        twin.reset(twin.start_pose(env.task.target))
        twin.hold(0.05)

    # The same bare model with MuJoCo's sleep flag off: its static geoms' poses recomputed each step.
    default = Twin(phantom, magnetics_mode="python")
    default.model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    mujoco.mj_resetData(default.model, default.data)

    def mj_bare(twin: Twin = bare) -> float:
        reset(twin)
        start = time.perf_counter()
        mujoco.mj_step(twin.model, twin.data, args.steps)
        return args.steps / (time.perf_counter() - start)

    def mj_plugin() -> float:
        reset(plugin)
        start = time.perf_counter()
        mujoco.mj_step(plugin.model, plugin.data, args.steps)
        return args.steps / (time.perf_counter() - start)

    # The replayed tip path at every physics step, for mujoco.rollout (mocap positions and quats).
    control_spec = mujoco.mjtState.mjSTATE_MOCAP_POS | mujoco.mjtState.mjSTATE_MOCAP_QUAT
    state_spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    reset(plugin)
    path = np.resize(route_tips[1:], (n_control, 2, 3))
    before = np.concatenate([plugin.tips_mm()[None], path[:-1]])
    fraction = np.arange(1, control_steps + 1) / control_steps
    mocap_pos = before[:, None] + fraction[None, :, None, None] * (path - before)[:, None]
    mocap_pos = mocap_pos.reshape(-1, 6)
    mocap_quat = np.broadcast_to(plugin.data.mocap_quat.reshape(1, 8), (len(mocap_pos), 8))
    route_control = np.ascontiguousarray(np.concatenate([mocap_pos, mocap_quat], axis=1))

    def rollout_route() -> float:
        reset(plugin)
        initial = np.empty(mujoco.mj_stateSize(plugin.model, state_spec))
        mujoco.mj_getState(plugin.model, plugin.data, initial, state_spec)
        start = time.perf_counter()
        mujoco.rollout.rollout(
            plugin.model, plugin.data, initial, route_control, control_spec=control_spec
        )
        return len(route_control) / (time.perf_counter() - start)

    def twin_step() -> float:
        reset(plugin)
        t0, start = plugin.time_s, time.perf_counter()
        for tips in np.resize(route_tips[1:], (n_control, 2, 3)):
            move_tips_to(plugin, tips, control_dt)
        return (plugin.time_s - t0) / dt / (time.perf_counter() - start)

    def env_step(env: NavigateEnv) -> float:
        env.reset(seed=0)
        t0, start = env.twin.time_s, time.perf_counter()
        for a in np.resize(actions, (n_control, 8)):
            env.step(a)
        return (env.twin.time_s - t0) / dt / (time.perf_counter() - start)

    loops = {
        REFERENCE: lambda: mj_bare(default),
        "bare mj_step (no magnets), static poses once": mj_bare,
        "mj_step with the magnet plugin": mj_plugin,
        ROUTE_LIMIT: rollout_route,
        "Twin.step at 30 Hz": twin_step,
        "NavigateEnv.step (state obs)": lambda: env_step(env),
        "NavigateEnv.step (state obs, magnetic_info=False)": lambda: env_step(lean),
    }
    rates: dict[str, list[float]] = {name: [] for name in loops}
    for _ in range(args.repeats):
        for name, fn in loops.items():
            rates[name].append(fn())
    rows = {name: float(np.median(v)) for name, v in rates.items()}

    conditions = ["fixed"] + ([] if args.no_bicast else ["bicast"])
    trials = {}
    for condition in conditions:
        config = StudyConfig(conditions=(condition,), tasks=(TASK,), participants=1, experienced=0)
        spec = study_trials([condition], [TASK], 1, 0)[0]
        run_one(config, spec)  # warm-up: imports, the costmap, the renderer, the network
        start = time.perf_counter()
        log = run_one(config, spec)["log"]
        wall = time.perf_counter() - start
        sim = float(log["time_s"][-1])
        trials[condition] = {"sim_s": sim, "wall_s": wall, "control_steps": len(log["time_s"])}
        rows[f"run_trial, {condition}, task {TASK}"] = sim / dt / wall

    base = rows[REFERENCE]
    skip = rows["bare mj_step (no magnets), static poses once"]
    table = {
        name: {
            "steps_per_s": rate,
            "real_time": rate * dt,
            "vs_bare": rate / base,
            "vs_bare_static_poses_once": rate / skip,
            "vs_route_limit": rate / rows[ROUTE_LIMIT],
        }
        for name, rate in rows.items()
    }
    result = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "mujoco": mujoco.__version__,
        "timestep_s": dt,
        "control_dt_s": control_dt,
        "steps_per_loop": args.steps,
        "repeats": args.repeats,
        "load_average_1min": {"before": load_before, "after": os.getloadavg()[0]},
        "layers": table,
        "trials": trials,
    }
    print(
        f"{phantom.spec.name!r}, {plugin.model.ngeom} geoms, dt {dt * 1e3:g} ms, median of "
        f"{args.repeats}; {result['machine']}, load {load_before:.1f}->{os.getloadavg()[0]:.1f}"
    )
    print(
        "| layer | steps/s | real time | vs bare `mj_step` | vs bare, static poses once "
        "| vs route C rollout |\n|---|---|---|---|---|---|"
    )
    for name, row in table.items():
        print(
            f"| {name} | {row['steps_per_s'] / 1e3:.1f}k | {row['real_time']:.1f}× "
            f"| {row['vs_bare']:.2f} | {row['vs_bare_static_poses_once']:.2f} "
            f"| {row['vs_route_limit']:.2f} |"
        )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
