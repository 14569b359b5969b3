"""Command-line options of the twin recording and stream (``bicast render``, ``benchmark``)."""

from __future__ import annotations

import argparse
import contextlib

# Size (px) of the microscope frames ``bicast render --rerun`` logs (JPEG): the video keeps the full size.
RENDER_FRAME_SIZE = (640, 480)


def add_render_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--rerun",
        metavar="FILE.rrd",
        help="also record the twin to a rerun file (open it with: rerun FILE.rrd)",
    )
    parser.add_argument(
        "--live",
        choices=("spawn", "web"),
        help="watch live in rerun: the native viewer (spawn) or the web viewer on 127.0.0.1 (web)",
    )


def add_benchmark_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--rerun",
        metavar="FILE.rrd",
        help="record every trial's twin (DIR/rerun/<trial>.rrd, merged into FILE.rrd at the end)",
    )
    parser.add_argument(
        "--stream",
        type=int,
        metavar="PORT",
        help="serve the twin stream (line-delimited JSON over TCP) on PORT while the study runs (0: a free port)",
    )
    parser.add_argument(
        "--stream-host",
        default="127.0.0.1",
        help="address the stream binds to (default 127.0.0.1, this machine only)",
    )
    parser.add_argument(
        "--live",
        choices=("spawn", "web"),
        help="watch every trial live in one rerun viewer: native (spawn) or web, on 127.0.0.1",
    )


def wrap_render_env(env, args: argparse.Namespace):
    """``env`` wrapped in a ``RerunRecorder`` when ``--rerun`` or ``--live`` is given."""
    if not (getattr(args, "rerun", None) or getattr(args, "live", None)):
        return env
    from bicast_sim.viz.wrappers import RerunRecorder

    return RerunRecorder(
        env, args.rerun, args.live, frames=RENDER_FRAME_SIZE, name=f"render task {args.task}"
    )


def study_observers_for(args: argparse.Namespace, config):
    """The ``observe`` factory of ``run_study`` for ``--rerun`` / ``--stream`` (None without them)."""
    if (
        getattr(args, "rerun", None) is None
        and getattr(args, "stream", None) is None
        and getattr(args, "live", None) is None
    ):
        return contextlib.nullcontext(None)
    from bicast_sim.study.protocol import study_trials
    from bicast_sim.viz.study_hooks import study_observers

    keys = [
        s.key
        for s in study_trials(
            list(config.conditions), list(config.tasks), config.participants, config.seed
        )
    ]
    return study_observers(
        args.out, keys, args.rerun, args.stream, args.stream_host, live=args.live
    )
