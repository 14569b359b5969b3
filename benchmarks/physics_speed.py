"""Speed of the physics twin: the main (planar) model with magnetics against the same model bare.

    python benchmarks/physics_speed.py            # default phantom, 3 repeats of 20k steps
    python benchmarks/physics_speed.py --steps 50000 --repeats 5

All variants run side by side in one process, interleaved, on one core (MuJoCo steps one model on one
thread); the ratios are what to compare across machines, the absolute numbers drift with load.
"""

from __future__ import annotations

import argparse
import platform
import time

import mujoco
import numpy as np

from bicast_sim.phantom import Phantom
from bicast_sim.physics.twin import Twin
from bicast_sim.resources import data_path


def _steps_per_s(fn, steps: int) -> float:
    start = time.perf_counter()
    fn(steps)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phantom", default=str(data_path("envs", "vascular_tree.toml")))
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    phantom = Phantom.from_file(args.phantom)
    plugin = Twin(phantom, magnetics_mode="plugin")
    python = Twin(phantom, magnetics_mode="python")
    dt = plugin.timestep_s
    moving = np.zeros((2, 4))
    moving[:, 0] = 1.0  # both tips along +x at 1 mm/s

    def reset(twin):
        twin.reset(twin.start_pose())
        twin.hold(0.05)

    def bare(n):  # the same model and state, no magnetic wrench at all
        mujoco.mj_step(python.model, python.data, n)

    def with_plugin(n):
        mujoco.mj_step(plugin.model, plugin.data, n)

    def twin_loop(n):  # what the environment does: 30 Hz commands, tips moved every step
        control = round(1 / 30 / dt)
        for _ in range(max(1, n // control)):
            plugin.step(moving, control * dt)

    def python_reference(n):
        python.advance(python.tips_mm(), python.tips_mm(), n)

    variants = {"bare mj_step": bare, "plugin mj_step": with_plugin, "plugin Twin.step @30 Hz": twin_loop, "Python reference": python_reference}
    results: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(args.repeats):
        for name, fn in variants.items():
            reset(python)
            reset(plugin)
            steps = args.steps if name != "Python reference" else max(500, args.steps // 20)
            results[name].append(_steps_per_s(fn, steps))

    print(f"phantom {phantom.spec.name!r}: {plugin.model.ngeom} geoms, dt {dt * 1e3:g} ms, "
          f"{args.repeats} repeats, median of each; {platform.processor() or platform.machine()}, "
          f"mujoco {mujoco.__version__}")
    base = np.median(results["bare mj_step"])
    for name, values in results.items():
        rate = float(np.median(values))
        print(f"  {name:26s} {rate:9.0f} steps/s   {rate / base:5.2f}x bare   {rate * dt:6.1f}x real time")


if __name__ == "__main__":
    main()
