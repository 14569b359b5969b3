"""Per-condition distributions of the study's metrics, one panel per metric, tasks side by side.

    python benchmarks/study_figure.py --from study/ --out benchmarks/results/study_seed0.png
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

METRICS = [("completion_time_s", "CT (s)"), ("path_length_cm", "PL (cm)"), ("collisions", "wall contacts"), ("smoothness", "S (normalised)")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--from", dest="study", required=True, help="a benchmark output folder")
    parser.add_argument("--out", required=True, help="PNG to write")
    args = parser.parse_args()
    rows = list(csv.DictReader(open(Path(args.study) / "trials.csv")))
    conditions = list(dict.fromkeys(r["condition"] for r in rows))
    tasks = list(dict.fromkeys(r["task"] for r in rows))
    fig, axes = plt.subplots(1, len(METRICS), figsize=(3.2 * len(METRICS), 3.2), constrained_layout=True)
    colours = plt.cm.tab10(np.arange(len(conditions)))
    for ax, (metric, label) in zip(axes, METRICS):
        width = 0.8 / len(conditions)
        for ci, c in enumerate(conditions):
            data = [[float(r[metric]) for r in rows if r["condition"] == c and r["task"] == t] for t in tasks]
            pos = np.arange(len(tasks)) + (ci - (len(conditions) - 1) / 2) * width
            bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, showfliers=True, manage_ticks=False)
            for box in bp["boxes"]:
                box.set(facecolor=colours[ci], alpha=0.6)
        ax.set_xticks(np.arange(len(tasks)), [f"task {t}" for t in tasks])
        ax.set_title(label)
        ax.grid(axis="y", alpha=0.3)
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[i], alpha=0.6) for i in range(len(conditions))]
    fig.legend(handles, conditions, loc="outside lower center", ncol=len(conditions))
    fig.savefig(args.out, dpi=130)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
