"""Study throughput of the local runner and the Ray backend, for 1 and 2 workers, in one run.

    MUJOCO_GL=egl python benchmarks/speed/backend_scaling.py          # 24 trials: 4 conditions x 3 tasks x 2
    MUJOCO_GL=egl python benchmarks/speed/backend_scaling.py --participants 4 --workers 1 2 4

Runs the same study (manual, fixed, discrete and oracle, tasks A-C, ``--participants`` synthetic
participants) from scratch with ``--workers`` N on the local runner and on a Ray instance of N CPUs
started here (``benchmark --backend ray`` without ``--address``; a cluster behaves the same per CPU),
checks that every run's trials.csv is byte-identical to the first, and reports wall time, trials per
second and trials per second per worker. The Ray instance is started before the timed study and its
start-up reported apart (``ray_start_s``): on a cluster the head and its nodes are up already; the
Ray workers' own start (processes, imports) stays inside the study's time, as the local runner's
spawned workers' does. Writes benchmarks/results/backend_scaling.json and a plot
of throughput against workers (backend_scaling.png).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from bicast_sim.study.benchmark import StudyConfig, run_study

CONDITIONS = ("manual", "fixed", "discrete", "oracle")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=2)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--backends", nargs="+", default=["local", "ray"])
    parser.add_argument("--out", default="benchmarks/results/backend_scaling.json")
    args = parser.parse_args()
    config = StudyConfig(
        conditions=CONDITIONS,
        tasks=("A", "B", "C"),
        participants=args.participants,
        experienced=min(2, args.participants),
    )
    n_trials = len(CONDITIONS) * 3 * args.participants
    runs, reference = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for workers in args.workers:
            for backend in args.backends:
                out = Path(tmp) / f"{backend}_{workers}"
                load = os.getloadavg()[0]
                start = time.perf_counter()
                startup = 0.0
                if backend == "ray":
                    # The Ray instance started first and timed apart: on a cluster it is up already.
                    import ray

                    ray.init(
                        address="local",
                        num_cpus=workers,
                        include_dashboard=False,
                        log_to_driver=False,
                    )
                    startup = time.perf_counter() - start
                try:
                    run_study(config, out, workers=workers, backend=backend)
                finally:
                    if backend == "ray":
                        ray.shutdown()
                wall = time.perf_counter() - start - startup
                csv = (out / "trials.csv").read_bytes()
                reference = csv if reference is None else reference
                run = {
                    "backend": backend,
                    "workers": workers,
                    "trials": n_trials,
                    "wall_s": wall,
                    "ray_start_s": startup,
                    "trials_per_s": n_trials / wall,
                    "trials_per_s_per_worker": n_trials / wall / workers,
                    "trials_csv_identical": csv == reference,
                    "load_average_1min_before": load,
                }
                runs.append(run)
                print(
                    f"{backend:5s} workers {workers}: {wall:6.1f} s (+{startup:.1f} s to start Ray), "
                    f"{run['trials_per_s']:.3f} "
                    f"trials/s, {run['trials_per_s_per_worker']:.3f} per worker, "
                    f"trials.csv {'identical' if run['trials_csv_identical'] else 'DIFFERENT'}"
                )
    result = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared)",
        "study": {"conditions": CONDITIONS, "tasks": "A,B,C", "participants": args.participants},
        "runs": runs,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    _plot(runs, Path(args.out).with_suffix(".png"))


def _plot(runs: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3.2), constrained_layout=True)
    for backend in sorted({r["backend"] for r in runs}):
        mine = sorted((r for r in runs if r["backend"] == backend), key=lambda r: r["workers"])
        ax.plot(
            [r["workers"] for r in mine], [r["trials_per_s"] for r in mine], "o-", label=backend
        )
    ax.set_xlabel("workers (CPUs)")
    ax.set_ylabel("trials / s")
    ax.set_xticks(sorted({r["workers"] for r in runs}))
    ax.set_ylim(bottom=0)
    ax.legend(title="backend")
    ax.set_title(f"study throughput, {runs[0]['trials']} trials")
    fig.savefig(path, dpi=150)


if __name__ == "__main__":
    main()
