"""``bicast dataset authority|tracking``: build (or resume) the datasets.

An interrupted build resumes when rerun with the same ``--out`` and settings; a folder holding
something else is refused with a message saying what.
"""

from __future__ import annotations

import argparse

from tqdm import tqdm

from bicast_sim.cli._common import command, size
from bicast_sim.datasets.authority import AuthorityBuildSettings, build_authority_dataset
from bicast_sim.datasets.tracking import TrackingBuildSettings, build_tracking_dataset
from bicast_sim.perception.estimators import ESTIMATORS
from bicast_sim.physics.plant import PLANT_MODES

EXAMPLES = """examples:
  bicast dataset authority --out data/authority --frames 5000 --workers 2
  bicast dataset tracking --out data/tracking --images 1500 --workers 2
  bicast dataset authority --backend ray --address 10.0.0.5:6379 --out /shared/authority"""


def run_authority(args: argparse.Namespace) -> int:
    """Build the authority dataset (LeRobot v3.0) and print its report."""
    settings = AuthorityBuildSettings(
        frames=args.frames,
        seed=args.seed,
        image_size=args.image_size,
        full_size=args.full_size,
        time_limit_s=args.time_limit,
        plant=args.plant,
        perception=args.perception,
    )
    with tqdm(total=args.frames, unit="frame", desc=f"authority dataset {args.out}") as bar:
        report = build_authority_dataset(args.out, settings, progress=bar.update, **_where(args))
    print(report.summary())
    return 0


def run_tracking(args: argparse.Namespace) -> int:
    """Build the tracking dataset (YOLO segmentation) and print its report."""
    w, h = args.size
    settings = TrackingBuildSettings(
        images=args.images,
        seed=args.seed,
        width=w,
        height=h,
        every=args.every,
        time_limit_s=args.time_limit,
    )
    with tqdm(total=args.images, unit="image", desc=f"tracking dataset {args.out}") as bar:
        report = build_tracking_dataset(args.out, settings, progress=bar.update, **_where(args))
    print(report.summary())
    return 0


def _where(args: argparse.Namespace) -> dict:
    """Where a build's episodes run: ``--workers``, ``--backend``, ``--address`` (``_shared``)."""
    return {"workers": args.workers, "backend": args.backend, "address": args.address}


def _shared(parser: argparse.ArgumentParser, out: str) -> None:
    parser.add_argument(
        "--out", default=out, help="output folder (an interrupted build resumes there)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the episodes")
    parser.add_argument(
        "--time-limit", type=float, default=30.0, help="simulated seconds per episode at most"
    )
    parser.add_argument(
        "--workers", type=int, default=1, help="processes (the dataset is identical for any count)"
    )
    parser.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="where episodes run: local processes, or Ray tasks (the dataset is the same; on a "
        "cluster of several machines --out must be on a file system they all share)",
    )
    parser.add_argument(
        "--address",
        help="with --backend ray: the cluster's head (HOST:PORT or 'auto'); default a Ray "
        "instance of --workers CPUs started here",
    )


def add_parser(subparsers) -> None:
    """Register ``dataset`` with its subcommands ``authority`` and ``tracking``."""
    dataset = command(
        subparsers,
        "dataset",
        "build the authority (LeRobot v3) or tracking (YOLO) dataset",
        epilog=EXAMPLES,
    )
    kinds = dataset.add_subparsers(dest="dataset", required=True)
    auth = command(
        kinds,
        "authority",
        "frames, FSR, safety, state and oracle labels of shared-control episodes (LeRobot v3.0)",
    )
    _shared(auth, "data/authority")
    auth.add_argument(
        "--frames", type=int, default=5000, help="frames to record at least (whole episodes)"
    )
    auth.add_argument(
        "--image-size", type=int, default=224, help="policy camera frame, px (square)"
    )
    auth.add_argument(
        "--full-size",
        type=size,
        default=None,
        help="also store the full microscope frame, WIDTHxHEIGHT (e.g. 1600x1200)",
    )
    auth.add_argument(
        "--plant",
        choices=PLANT_MODES,
        default="randomized",
        help="physics of each episode: the nominal model, or a plant drawn per episode "
        "(docs/plant_and_perception.md)",
    )
    auth.add_argument(
        "--perception",
        choices=ESTIMATORS,
        default="model",
        help="what the pilot and the driving policy see and the safety stream records (labels "
        "keep the truth), as benchmark --perception",
    )
    auth.set_defaults(func=run_authority)
    trk = command(
        kinds,
        "tracking",
        "microscope images with exact robot and tip instance polygons (YOLO segmentation)",
    )
    _shared(trk, "data/tracking")
    trk.add_argument(
        "--images",
        type=int,
        default=1500,
        help="images to write at least (whole episodes), a third per task",
    )
    trk.add_argument("--size", type=size, default="800x600", help="image size WIDTHxHEIGHT")
    trk.add_argument(
        "--every", type=int, default=2, help="keep every n-th control step (2: every other)"
    )
    trk.set_defaults(func=run_tracking)
