"""The ``bicast`` command line.

    bicast demo                       # drive the robot along the route to target A and report
    bicast demo --target C --speed 0.8 --phantom envs/vascular_tree.toml
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

import numpy as np

DEFAULT_PHANTOM = "vascular_tree.toml"


def _load_phantom(path: str | None):
    from bicast_sim.phantom import Phantom
    from bicast_sim.resources import data_path

    return Phantom.from_file(path if path else data_path("envs", DEFAULT_PHANTOM))


def cmd_demo(args: argparse.Namespace) -> int:
    """A short simulated manoeuvre: the scripted rod-following law brings the robot along a route."""
    from bicast_sim.physics.manoeuvres import follow_route
    from bicast_sim.physics.twin import Twin

    phantom = _load_phantom(args.phantom)
    twin = Twin(phantom, kind=args.model, magnetics_mode=args.magnetics)
    route = phantom.route(args.target)
    twin.reset(twin.start_pose(args.target))
    print(f"phantom {phantom.spec.name!r}: target {args.target} at node {route.nodes[-1]!r}, route "
          f"{route.length_mm:.1f} mm through {len(route.bifurcations)} bifurcation(s), narrowest {route.width_mm.min():.2f} mm")
    print(f"model {args.model}, dt {twin.timestep_s * 1e3:g} ms, magnetics: {twin.magnetics_mode}; "
          f"robot {twin.physical.mass_g * 1e3:.1f} mg, net weight {twin.physical.weight_uN - twin.physical.buoyancy_uN:.0f} µN")
    wall_start = time.perf_counter()
    log = follow_route(twin, args.target, speed_mm_s=args.speed, max_time_s=args.max_time)
    wall = time.perf_counter() - wall_start
    a = log.arrays()
    goal = route.point_at(route.length_mm - 0.5 * twin.config.robot.length_mm - 0.5)
    remaining = float(np.hypot(*(a["pose"][-1, :2] - goal)))
    x, y, yaw = a["pose"][-1]
    print(f"after {twin.time_s:.1f} s simulated ({wall:.1f} s wall, {twin.time_s / wall:.0f}x real time):")
    print(f"  robot at ({x:.2f}, {y:.2f}) mm, heading {np.degrees(yaw):.0f} deg; {remaining:.2f} mm from the goal "
          f"({'reached' if remaining < 0.5 else 'NOT reached'})")
    print(f"  path length {log.path_length_mm:.1f} mm, wall contacts {log.contact_events}, "
          f"closest approach to a wall {a['clearance_mm'].min():.2f} mm")
    print(f"  magnetic pull onto the lid {a['vertical_force_uN'].min() / 1e3:.1f}-{a['vertical_force_uN'].max() / 1e3:.1f} mN, "
          f"|pitch torque| <= {np.abs(a['pitch_torque_uNmm']).max():.0f} uN*mm, "
          f"{'stayed on the lid' if not twin.off_lid() else 'FELL OFF THE LID'}")
    return 0 if remaining < 0.5 else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bicast", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="drive the robot along a route and report what happened")
    demo.add_argument("--target", default="A", help="target label of the phantom (default A)")
    demo.add_argument("--phantom", help=f"phantom file (.toml/.json); default envs/{DEFAULT_PHANTOM}")
    demo.add_argument("--speed", type=float, default=1.0, help="reference speed along the route, mm/s")
    demo.add_argument("--max-time", type=float, default=60.0, help="simulated time limit, s")
    demo.add_argument("--model", choices=("planar", "free"), default="planar")
    demo.add_argument("--magnetics", choices=("auto", "plugin", "python"), default="auto")
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    from bicast_sim.phantom import PhantomError

    try:
        return args.func(args)
    except (PhantomError, KeyError, ValueError) as exc:
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"bicast: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
