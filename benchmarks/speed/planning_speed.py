"""Speed of the path planner: one costmap per phantom, then many plans on it.

    python benchmarks/speed/planning_speed.py                      # vascular tree, 1600×1200 and 800×600
    python benchmarks/speed/planning_speed.py --plans 50 --seed 1 --full-resolution
    python benchmarks/speed/planning_speed.py --tree-vessels 64      # a generated 64-vessel tree

Prints the costmap build time and median / p90 of ``plan_path`` (search + smoothing) and of
``tip_waypoints`` over random pairs of points where the robot fits and over the routes A, B, C
(start node → target node). ``--full-resolution`` also times the search on the mask's own pixels
(``planning_cell_mm=None``). The budget is 50 ms median per plan at 1600×1200.

``--tree-vessels N`` replaces the phantom by a generated binary tree of N vessels (an entrance stub, a
trunk and complete levels of bifurcations, straight channels narrowing 3.5 → 1.8 mm, 7 mm long per
level, branches fanning out so that the leaves stand 3 mm apart; targets: the first, middle and last
leaf): the planner's cost on a large phantom at the same 1600×1200 microscope resolution, so at a
coarser mm/px.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from bicast_sim.control import Costmap, PlanningError, plan_path, tip_waypoints
from bicast_sim.phantom import Phantom
from bicast_sim.phantom.spec import phantom_from_dict
from bicast_sim.resources import data_path


def _ms(values: list[float]) -> str:
    a = 1e3 * np.asarray(values)
    return f"median {np.median(a):6.1f} ms  p90 {np.percentile(a, 90):6.1f} ms  (n={len(a)})"


def _stats_ms(values: list[float]) -> dict:
    a = 1e3 * np.asarray(values)
    return {"median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90)), "n": len(a)}


def _random_pairs(
    costmap: Costmap, n: int, rng: np.random.Generator
) -> list[tuple[np.ndarray, np.ndarray]]:
    rows, cols = np.nonzero(costmap.feasible)
    pick = rng.integers(0, len(rows), size=(n, 2))
    centres = costmap.calibration.to_mm(np.stack([cols, rows], axis=1) + 0.5)
    return [(centres[i], centres[j]) for i, j in pick]


def tree_phantom(vessels: int) -> Phantom:
    """A binary tree of ``vessels`` channels (module docstring): an entrance stub, a trunk and
    complete levels of bifurcations; ``vessels`` = 2^k (k ≥ 2)."""
    levels = round(math.log2(vessels)) if vessels > 0 else 0
    if 2**levels != vessels or levels < 2:
        raise ValueError(f"--tree-vessels must be a power of two ≥ 4, got {vessels}")
    widths = np.linspace(3.5, 1.8, levels)  # trunk, then each level of branches
    leaf_pitch, level_mm = 3.0, 7.0
    nodes = {"entrance": [-3.0, 0.0], "inlet": [0.0, 0.0], "root": [4.0, 0.0]}
    edges = [("entrance", "inlet", float(widths[0])), ("inlet", "root", float(widths[0]))]
    frontier = [("root", 0.0)]
    for level in range(1, levels):
        spread = leaf_pitch * 2 ** (levels - 1 - level) / 2  # half the y gap of this level's pair
        grown = []
        for name, y in frontier:
            for side, sign in (("l", 1.0), ("r", -1.0)):
                child = f"{name}{side}"
                nodes[child] = [4.0 + level * level_mm, y + sign * spread]
                edges.append((name, child, float(widths[level])))
                grown.append((child, y + sign * spread))
        frontier = grown
    leaves = [name for name, _ in frontier]
    picks = {"first": leaves[0], "middle": leaves[len(leaves) // 2], "last": leaves[-1]}
    spec = {
        "name": f"tree-{len(edges)}",
        "start": "entrance",
        "nodes": nodes,
        "targets": picks,
        "vessels": [{"from": a, "to": b, "width_mm": w} for a, b, w in edges],
    }
    return Phantom(phantom_from_dict(spec, f"tree of {len(edges)} vessels"))


def bench(
    phantom: Phantom, size: tuple[int, int], plans: int, seed: int, cell: float | None
) -> dict:
    mask = phantom.free_space_mask(*size)
    t = time.perf_counter()
    costmap = Costmap.from_mask(mask, planning_cell_mm=cell)
    build = time.perf_counter() - t
    grid = costmap.grid
    label = "mask pixels" if cell is None else f"{cell} mm cells"
    print(
        f"\n{size[0]}×{size[1]} px ({mask.calibration.mm_per_px:.4f} mm/px), search on {label}: "
        f"grid {grid.shape[1]}×{grid.shape[0]} of {grid.calibration.mm_per_px:.4f} mm; "
        f"costmap built in {1e3 * build:.0f} ms"
    )
    rng = np.random.default_rng(seed)
    times, tips, lengths = [], [], []
    for a, b in _random_pairs(costmap, plans, rng):
        t = time.perf_counter()
        try:
            path = plan_path(costmap, a, b)
        except PlanningError:
            continue
        times.append(time.perf_counter() - t)
        lengths.append(path.length_mm)
        if path.length_mm > 3.5:
            t = time.perf_counter()
            tip_waypoints(path)
            tips.append(time.perf_counter() - t)
    print(
        f"  random pairs   plan_path      {_ms(times)}  lengths {np.min(lengths):.1f}-{np.max(lengths):.1f} mm"
    )
    print(f"  random pairs   tip_waypoints  {_ms(tips)}")
    result = {
        "size_px": list(size),
        "search_cell_mm": cell,
        "costmap_build_ms": 1e3 * build,
        "plan_path_random_pairs": _stats_ms(times),
        "tip_waypoints": _stats_ms(tips),
        "routes": {},
    }
    for target in phantom.spec.targets:
        route = phantom.route(target)
        runs = []
        for _ in range(max(5, plans // 4)):
            t = time.perf_counter()
            path = plan_path(costmap, route.points_mm[0], route.points_mm[-1])
            runs.append(time.perf_counter() - t)
        print(
            f"  route {target:<8} plan_path      {_ms(runs)}  length {path.length_mm:.2f} mm "
            f"(centerline {route.length_mm:.2f}), min wall distance {path.min_clearance_mm:.3f} mm"
        )
        result["routes"][target] = {**_stats_ms(runs), "length_mm": path.length_mm}
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phantom", default=str(data_path("envs", "vascular_tree.toml")))
    parser.add_argument("--plans", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--full-resolution", action="store_true")
    parser.add_argument(
        "--tree-vessels", type=int, default=0, help="plan on a generated tree of N vessels instead"
    )
    parser.add_argument(
        "--out", default="benchmarks/results/planning_speed.json", help="results file"
    )
    args = parser.parse_args()
    phantom = (
        tree_phantom(args.tree_vessels) if args.tree_vessels else Phantom.from_file(args.phantom)
    )
    print(
        f"{phantom.name}: {platform.processor() or platform.machine()}, python {platform.python_version()}"
    )
    runs = []
    for size in ((1600, 1200), (800, 600)):
        runs.append(bench(phantom, size, args.plans, args.seed, 0.05))
        if args.full_resolution:
            runs.append(bench(phantom, size, args.plans, args.seed, None))
    record = {
        "command": shlex.join(["python", *sys.argv]),
        "machine": platform.processor() or platform.machine(),
        "phantom": phantom.name,
        "runs": runs,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
