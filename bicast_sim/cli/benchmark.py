"""``bicast benchmark`` (also the ``benchmark`` console command): the synthetic user study."""

from __future__ import annotations

import argparse
import time

from tqdm import tqdm

from bicast_sim.authority import load_policy
from bicast_sim.authority.guard import PolicyTimeout, call_with_timeout, check_timeout
from bicast_sim.cli import viz
from bicast_sim.cli._common import command
from bicast_sim.env.tasks import resolve_task
from bicast_sim.perception.estimators import ESTIMATORS
from bicast_sim.phantom import Phantom
from bicast_sim.physics.plant import PLANT_MODES
from bicast_sim.study.benchmark import (
    BACKENDS,
    CONDITIONS,
    DEFAULT_POLICY_TIMEOUT_S,
    TASKS,
    StudyConfig,
    parse_list,
    run_study,
)
from bicast_sim.study.protocol import study_trials

EXAMPLES = """examples:
  bicast benchmark --out study
  bicast benchmark --condition manual,bicast --task C --participants 4 --workers 2 --out study_c
  bicast benchmark --phantom my_phantom.toml --out study_mine
  bicast benchmark --condition fixed-sweep --plant randomized --out headroom
  bicast benchmark --condition related-work,oracle --task A --out related
  bicast benchmark --backend ray --address 10.0.0.5:6379 --participants 200 --out big"""


def study_config(args: argparse.Namespace) -> StudyConfig:
    """The study the flags ask for; every task resolved, so that an unknown one fails before any
    trial runs."""
    tasks = parse_list(args.task, TASKS, "task")
    if args.phantom and args.task == "all":
        tasks = tuple(Phantom.from_file(args.phantom).spec.targets)
    config = StudyConfig(
        conditions=parse_list(args.condition, CONDITIONS, "condition"),
        tasks=tasks,
        participants=args.participants,
        experienced=min(args.experienced, args.participants),
        seed=args.seed,
        phantom=args.phantom,
        perception=args.perception,
        plant=args.plant,
    )
    for task in config.tasks:
        resolve_task(task, config.phantom)
    for condition in config.conditions:  # a policy named by import path: fail before any trial
        if ":" in condition:
            try:
                call_with_timeout(load_policy, check_timeout(args.policy_timeout_s), condition)
            except PolicyTimeout as exc:
                raise PolicyTimeout(f"policy {condition!r}: its construction {exc}") from None
    return config


def run(args: argparse.Namespace) -> int:
    """Run the synthetic user study and write trials.csv, summary.json and report.md."""
    config = study_config(args)
    total = len(
        study_trials(list(config.conditions), list(config.tasks), config.participants, config.seed)
    )
    start = time.perf_counter()
    with (
        viz.study_observers_for(args, config) as observe,  # --rerun / --stream / --live
        tqdm(total=total, unit="trial", desc="benchmark") as bar,
    ):
        summary = run_study(
            config,
            args.out,
            workers=args.workers,
            progress=bar.update,
            observe=observe,
            backend=args.backend,
            address=args.address,
            force=args.force,
            policy_timeout_s=args.policy_timeout_s,
        )
    print(
        f"{total} trials in {time.perf_counter() - start:.0f} s -> "
        f"{args.out}/trials.csv, summary.json, report.md"
    )
    for task, entry in summary["per_task"].items():
        rates = ", ".join(
            f"{c} {100 * s['success_rate']:.0f} %" for c, s in entry["conditions"].items()
        )
        print(f"  task {task}: success {rates}")
    for failed in summary.get("failed_trials", []):
        print(
            f"  failed: participant {failed['participant']}, {failed['condition']}, task "
            f"{failed['task']}: {failed['failure']}"
        )
    return 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The study's flags (shared by ``bicast benchmark`` and the ``benchmark`` command)."""
    parser.add_argument(
        "--condition",
        default="all",
        help=f"{', '.join(CONDITIONS)}, comma-separated, 'all', 'fixed-sweep' (constant α 0-0.9, "
        "oracle and bicast: the headroom study), the related-work schemes zhong, li, raphalen "
        "('related-work': all three), the learned baselines ppo, mao ('learned': both; the rl "
        "extra), a constant 'alpha0.3', or package.module:Class",
    )
    parser.add_argument(
        "--task",
        default="all",
        help=f"{', '.join(TASKS)}, comma-separated or 'all' (with --phantom: that file's targets)",
    )
    parser.add_argument(
        "--participants", type=int, default=8, help="synthetic participants per condition"
    )
    parser.add_argument(
        "--experienced", type=int, default=2, help="how many of the participants are experienced"
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the participants and trial order"
    )
    parser.add_argument(
        "--out", default="study", help="output folder (an interrupted run resumes there)"
    )
    parser.add_argument(
        "--phantom", help="phantom file (.toml/.json); --task then names its targets"
    )
    parser.add_argument(
        "--workers", type=int, default=1, help="processes (results are identical for any count)"
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="where trials run: local processes, or Ray tasks (results are identical)",
    )
    parser.add_argument(
        "--address",
        help="with --backend ray: the cluster's head (HOST:PORT or 'auto'); default a Ray "
        "instance of --workers CPUs started here",
    )
    parser.add_argument(
        "--perception",
        choices=ESTIMATORS,
        default="model",
        help="what the pilot and the policies see of the robot: simulator truth, the RGB tracker "
        "(renders every step, ~0.14 s a step) or the perception model fitted to the tracker",
    )
    parser.add_argument(
        "--plant",
        choices=PLANT_MODES,
        default="randomized",
        help="the physics of each trial: the nominal model, or a plant drawn per participant and "
        "task (magnets, mounting, friction, oil, widths, camera; docs/plant_and_perception.md) "
        "that the planner does not know",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into a non-empty --out that holds no study (files of the study's names are "
        "replaced)",
    )
    parser.add_argument(
        "--policy-timeout-s",
        type=float,
        default=DEFAULT_POLICY_TIMEOUT_S,
        help="per-step limit of a policy call; a trial over it fails (its 'failure' column says "
        "why) and the study goes on ('inf': no limit)",
    )
    viz.add_benchmark_arguments(parser)  # --rerun FILE.rrd, --stream PORT, --live


def add_parser(subparsers) -> None:
    """Register ``benchmark``."""
    parser = command(
        subparsers,
        "benchmark",
        "the synthetic user study: conditions x tasks x participants",
        epilog=EXAMPLES,
    )
    add_arguments(parser)
    parser.set_defaults(func=run)
