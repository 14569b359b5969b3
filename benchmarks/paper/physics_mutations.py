"""Mutation testing of the physics: does ``tests/physics`` notice a contributor's physics mistake,
and does it without the golden trajectories?

    python benchmarks/paper/physics_mutations.py --jobs 1            # all mutations (~15 s each, 1 core)
    python benchmarks/paper/physics_mutations.py --only tip_magnet_length oil_density
    python benchmarks/paper/physics_mutations.py --list

Each mutation is one textual edit of one file (the edited text must occur exactly once), applied to
a private copy of the repository (tracked and untracked, non-ignored files, as ``git ls-files``
lists them) in a temporary folder, with its own ``BICAST_CACHE_DIR`` so that the C magnet plugin is
rebuilt from the mutated source. Two runs per mutation:

1. ``pytest -q -x tests/physics`` without the golden-trajectory test: the semantic tests alone;
2. the golden-trajectory test alone.

A mutation is *killed* by a run that fails (or errors, or passes its time limit); killed "with the
golden test" means either run failed, the result of one full ``tests/physics`` run. The unmutated copy
runs first and must pass both, else the script stops. Results (score with and without the golden
test, which test killed each mutation, the survivors) go to
``benchmarks/results/physics_mutations.{json,md}``.

The mutations are of the kinds a contributor gets wrong (a constant, a unit, a sign, a formula, a
threshold, a geometry offset, in the Python physics and in the C plugin), chosen *not* to repeat the
13 of issue #18, so that the suite is not tuned to its own exam.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]  # benchmarks/paper/ is two below the root
RESULTS = REPO / "benchmarks" / "results"
GOLDEN_TEST = "tests/physics/test_integration.py::test_golden_trajectories"


@dataclass(frozen=True)
class Mutation:
    """One single-point edit: replace ``old`` (occurring exactly once in ``path``) by ``new``."""

    name: str
    path: str
    old: str
    new: str
    why: str  # the mistake it stands for


P = "bicast_sim/physics/"
MUTATIONS = (
    Mutation(
        "tip_magnet_length",
        P + "magnetics.py",
        "TIP_MAGNET = CylinderMagnet(diameter_mm=1.0, length_mm=2.0)",
        "TIP_MAGNET = CylinderMagnet(diameter_mm=1.0, length_mm=2.2)",
        "tip magnet 2.2 mm long instead of 2 mm",
    ),
    Mutation(
        "robot_magnet_diameter",
        P + "magnetics.py",
        "ROBOT_MAGNET = CylinderMagnet(diameter_mm=1.0, length_mm=1.0)",
        "ROBOT_MAGNET = CylinderMagnet(diameter_mm=0.9, length_mm=1.0)",
        "robot magnets Ø0.9 mm instead of Ø1 mm",
    ),
    Mutation(
        "gilbert_gradient_sign",
        P + "magnetics.py",
        "np.eye(3)) - 3.0 * np.einsum(",
        "np.eye(3)) + 3.0 * np.einsum(",
        "sign of the r rᵀ term of a charge's field gradient (Python reference)",
    ),
    Mutation(
        "disc_centre_weight_python",
        P + "magnetics.py",
        "_DISC_CENTRE_WEIGHT = 0.25",
        "_DISC_CENTRE_WEIGHT = 0.2",
        "face-disc quadrature weight of the centre charge (Python reference)",
    ),
    Mutation(
        "plugin_ring_radius",
        P + "magnet_plugin.c",
        "double ring_r = sqrt(2.0 / 3.0) * c->tip_radius_m;",
        "double ring_r = sqrt(1.0 / 2.0) * c->tip_radius_m;",
        "face-disc ring radius R·√(1/2) instead of R·√(2/3) (C plugin)",
    ),
    Mutation(
        "plugin_gradient_sign",
        P + "magnet_plugin.c",
        "f[i] += qk_d3 * mom[i] - g_rm * r[i];",
        "f[i] += qk_d3 * mom[i] + g_rm * r[i];",
        "sign of the r rᵀ term of the force (C plugin)",
    ),
    Mutation(
        "oil_density",
        P + "config.py",
        "density_g_mm3: float = 9.8e-4",
        "density_g_mm3: float = 1.1e-3",
        "oil density 1.1 g/cm³ instead of 0.98 (buoyancy)",
    ),
    Mutation(
        "resin_density",
        P + "config.py",
        "body_density_g_mm3: float = 1.15e-3",
        "body_density_g_mm3: float = 1.25e-3",
        "resin density 1.25 g/cm³ instead of 1.15 (mass)",
    ),
    Mutation(
        "gravcomp_formula",
        P + "model.py",
        "gravcomp=buoyant_mass / mass,",
        "gravcomp=buoyant_mass / (mass + buoyant_mass),",
        "buoyancy as a fraction of the wrong mass",
    ),
    Mutation(
        "wall_box_thickness",
        P + "config.py",
        "wall_thickness_mm: float = 1.0",
        "wall_thickness_mm: float = 0.5",
        "side-wall collision boxes 0.5 mm thick",
    ),
    Mutation(
        "lid_thickness",
        P + "config.py",
        "lid_thickness_mm: float = 1.0",
        "lid_thickness_mm: float = 0.8",
        "lid 0.8 mm thick",
    ),
    Mutation(
        "solimp_width",
        P + "config.py",
        "solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 1e-3, 0.5, 2.0)",
        "solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 1e-2, 0.5, 2.0)",
        "contact impedance ramp 10 µm instead of 1 µm",
    ),
    Mutation(
        "contact_dampratio",
        P + "config.py",
        "dampratio: float = 1.0",
        "dampratio: float = 0.5",
        "contacts under-damped (damping ratio 0.5)",
    ),
    Mutation(
        "friction_cone",
        P + "model.py",
        "opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC",
        "opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL",
        "pyramidal instead of elliptic friction cone",
    ),
    Mutation(
        "fast_timestep",
        P + "config.py",
        "fast_timestep_s: float = 1.25e-4",
        "fast_timestep_s: float = 2.5e-4",
        "snaps stepped at 0.25 ms instead of 0.125 ms",
    ),
    Mutation(
        "wall_timestep",
        P + "config.py",
        "wall_contact_timestep_s: float = 5e-4",
        "wall_contact_timestep_s: float = 1e-3",
        "no refinement at a wall",
    ),
    Mutation(
        "off_lid_threshold",
        P + "config.py",
        "off_lid_mm: float = 0.01",
        "off_lid_mm: float = 0.1",
        "a robot 0.1 mm off the lid still counts as on it",
    ),
    Mutation(
        "spin_speed_lever",
        P + "twin.py",
        "for w in v[3:])) * self._half_length_mm  # spin × half-length",
        "for w in v[3:])) * 0.5 * self._half_length_mm  # spin × half-length",
        "spin counted at a quarter body length instead of the half-length",
    ),
    Mutation(
        "yaw_damping_coefficient",
        P + "fluid.py",
        "delta_rot = -0.662 + 0.917 / p - 0.050 / p**2",
        "delta_rot = -0.562 + 0.917 / p - 0.050 / p**2",
        "end correction of the slender-body rotational drag (yaw damping)",
    ),
    Mutation(
        "micronewton_conversion",
        P + "units.py",
        "UN_PER_N = 1e6  # µN per N",
        "UN_PER_N = 1e5  # µN per N",
        "N → µN factor 1e5",
    ),
    Mutation(
        "shaft_angle",
        P + "config.py",
        "shaft_angle_deg: float = 45.0",
        "shaft_angle_deg: float = 50.0",
        "manipulator shaft inclined 50° instead of 45°",
    ),
    Mutation(
        "robot_length",
        P + "config.py",
        "    length_mm: float = 4.0\n",
        "    length_mm: float = 4.4\n",
        "robot 4.4 mm long (magnets and trap move out)",
    ),
    Mutation(
        "magnet_site_offset",
        P + "model.py",
        "name=site, pos=[sign * offset, 0.0, 0.0]",
        "name=site, pos=[sign * 0.9 * offset, 0.0, 0.0]",
        "robot magnet sites (where the wrench acts) 10 % closer to the centre than the magnets",
    ),
    Mutation(
        "tips_one_step_behind",
        P + "stepper.c",
        "place_tips(d, s, start, delta, (double)(j + 1));",
        "place_tips(d, s, start, delta, (double)j);",
        "tips placed where they are at the start of each step, not at its end (C loop)",
    ),
    Mutation(
        "planar_timestep",
        P + "config.py",
        "planar_timestep_s: float = 1e-3",
        "planar_timestep_s: float = 8e-4",
        "base step 0.8 ms (a 30 Hz control step becomes 42 steps)",
    ),
    Mutation(
        "plugin_tip_half_length",
        P + "magnet_plugin.c",
        "double half = 0.5 * c->tip_length_m;",
        "double half = 0.45 * c->tip_length_m;",
        "tip face charges 10 % too close to the tip centre (C plugin)",
    ),
    Mutation(
        "buoyant_volume",
        P + "model.py",
        "buoyant_mass = oil.density_g_mm3 * robot.volume_mm3",
        "buoyant_mass = oil.density_g_mm3 * robot.magnet_volume_mm3",
        "buoyancy of the magnets' volume only",
    ),
    Mutation(
        "gravity_units",
        P + "units.py",
        "GRAVITY_MM_S2 = 9810.0",
        "GRAVITY_MM_S2 = 981.0",
        "gravity in cm/s² in a mm model",
    ),
    # Issue 13 item 3: the lid's Coulomb stick and the flat-ended cylinder.
    Mutation(
        "noslip_off",
        P + "config.py",
        "    noslip_iterations: int = 10\n",
        "    noslip_iterations: int = 0\n",
        "no noslip solver: the soft friction cone creeps below µN",
    ),
    Mutation(
        "stick_slip_swapped",
        P + "stepper.c",
        "speed > s->stick_speed ? s->mu_kinetic : s->mu_static",
        "speed > s->stick_speed ? s->mu_static : s->mu_kinetic",
        "static and kinetic µ swapped in the stick/slip switch",
    ),
    Mutation(
        "phantom_static_mu",
        P + "model.py",
        "contact = _contact_params(config, dt, config.contact.kinetic_mu)",
        "contact = _contact_params(config, dt, config.contact.friction)",
        "phantom geoms at the static µ: a contact's larger µ never drops to the kinetic one",
    ),
    Mutation(
        "stick_band_wide",
        P + "config.py",
        "    stick_speed_mm_s: float = 1e-3\n",
        "    stick_speed_mm_s: float = 1.0\n",
        "stick band 1 mm/s: a robot sliding slowly counts as stuck (static µ)",
    ),
    Mutation(
        "lid_shoe_lever",
        P + "model.py",
        "lever = 0.25 * robot.length_mm",
        "lever = 0.5 * robot.length_mm",
        "lid contacts at the rims (yaw friction lever L/2, not the line load's L/4)",
    ),
    Mutation(
        "collision_cylinder_short",
        P + "model.py",
        "size=[robot.radius_mm, 0.5 * robot.length_mm, 0]",
        "size=[robot.radius_mm, 0.5 * robot.length_mm - robot.radius_mm, 0]",
        "collision cylinder as long as the capsule's straight part (rims 0.6 mm short each end)",
    ),
)


def repository_files(root: Path) -> list[str]:
    """Tracked and untracked, non-ignored files of the repository at ``root``."""
    out = subprocess.run(
        ["git", "-C", str(root), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        capture_output=True,
        check=True,
    ).stdout
    return [name for name in out.decode().split("\0") if name and (root / name).is_file()]


def make_copy(dest: Path, mutation: Mutation | None) -> None:
    for name in repository_files(REPO):
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / name, target)
    if mutation is None:
        return
    path = dest / mutation.path
    text = path.read_text()
    count = text.count(mutation.old)
    if count != 1:
        raise ValueError(
            f"mutation {mutation.name!r}: {mutation.old!r} occurs {count} times in "
            f"{mutation.path}, expected exactly once"
        )
    path.write_text(text.replace(mutation.old, mutation.new))


_FAILED = re.compile(r"^(FAILED|ERROR) (\S+)", re.MULTILINE)


def run_pytest(copy: Path, args: list[str], timeout_s: float) -> dict:
    """Run pytest in ``copy``; returns passed, the first failing test id and the wall time."""
    env = dict(os.environ)
    env.update(
        BICAST_CACHE_DIR=str(copy / ".mutation_cache"),
        MUJOCO_GL=env.get("MUJOCO_GL", "egl"),
        PYTHONPATH=str(copy),
        PYTHONDONTWRITEBYTECODE="1",
    )
    argv = [sys.executable, "-m", "pytest", "-q", "-x", "-rfE", "-p", "no:cacheprovider", *args]
    start = time.perf_counter()
    try:
        proc = subprocess.run(
            argv, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout_s, check=False
        )
    except subprocess.TimeoutExpired:
        return {"passed": False, "killer": f"timeout after {timeout_s:.0f} s", "wall_s": timeout_s}
    wall = time.perf_counter() - start
    if proc.returncode == 0:
        return {"passed": True, "killer": None, "wall_s": wall}
    found = _FAILED.search(proc.stdout)
    tail = (proc.stdout + proc.stderr).strip().splitlines()[-1:] or ["(no output)"]
    killer = found.group(2) if found else f"exit {proc.returncode}: {tail[0]}"
    return {"passed": False, "killer": killer, "wall_s": wall}


def evaluate(mutation: Mutation | None, timeout_s: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="bicast_mutation_") as tmp:
        copy = Path(tmp)
        make_copy(copy, mutation)
        semantic = run_pytest(copy, ["tests/physics", "--deselect", GOLDEN_TEST], timeout_s)
        golden = run_pytest(copy, [GOLDEN_TEST], timeout_s)
    name = "(none)" if mutation is None else mutation.name
    return {
        "name": name,
        "killed_without_golden": not semantic["passed"],
        "killed_by_golden": not golden["passed"],
        "killed_with_golden": not (semantic["passed"] and golden["passed"]),
        "semantic_killer": semantic["killer"],
        "golden_killer": golden["killer"],
        "wall_s": round(semantic["wall_s"] + golden["wall_s"], 1),
        **({} if mutation is None else asdict(mutation)),
    }


def write_results(results: list[dict], baseline: dict, elapsed_s: float) -> None:
    n = len(results)
    without = sum(r["killed_without_golden"] for r in results)
    with_golden = sum(r["killed_with_golden"] for r in results)
    summary = {
        "mutations": n,
        "killed_without_golden": without,
        "killed_with_golden": with_golden,
        "survivors_without_golden": [r["name"] for r in results if not r["killed_without_golden"]],
        "survivors_with_golden": [r["name"] for r in results if not r["killed_with_golden"]],
        "baseline_wall_s": baseline["wall_s"],
        "elapsed_s": round(elapsed_s, 1),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "command": "python benchmarks/paper/physics_mutations.py " + " ".join(sys.argv[1:]),
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "physics_mutations.json").write_text(
        json.dumps({"summary": summary, "results": results}, indent=2, ensure_ascii=False) + "\n"
    )
    survivors = ", ".join(summary["survivors_without_golden"]) or "none"
    lines = [
        "# Physics mutation score",
        "",
        f"`{summary['command']}` — {n} single-point mutations of the physics (see the script).",
        "",
        (
            "- killed by the semantic tests alone (`tests/physics` without the golden test): "
            f"**{without}/{n}**"
        ),
        f"- killed with the golden test: **{with_golden}/{n}**",
        f"- survivors without the golden test: {survivors}",
        f"- unmutated `tests/physics` wall time (both runs): {baseline['wall_s']} s",
        "",
        "| mutation | what | killed by (semantic) | golden |",
        "|---|---|---|---|",
    ]
    for r in results:
        semantic = r["semantic_killer"] or "**survived**"
        golden = "killed" if r["killed_by_golden"] else "passed"
        lines.append(f"| `{r['name']}` | {r['why']} | `{semantic}` | {golden} |")
    (RESULTS / "physics_mutations.md").write_text("\n".join(lines) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=1, help="mutations run in parallel")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run only these mutations")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--timeout", type=float, default=600.0, help="per pytest run (s)")
    parser.add_argument("--no-write", action="store_true", help="print only, keep the results")
    args = parser.parse_args()
    if args.jobs < 1:
        parser.error("--jobs must be ≥ 1")
    if args.list:
        for m in MUTATIONS:
            print(f"{m.name:28s} {m.path:36s} {m.why}")
        return
    chosen = list(MUTATIONS)
    if args.only:
        unknown = sorted(set(args.only) - {m.name for m in MUTATIONS})
        if unknown:
            parser.error(f"unknown mutation(s): {', '.join(unknown)}; see --list")
        chosen = [m for m in MUTATIONS if m.name in args.only]

    start = time.perf_counter()
    baseline = evaluate(None, args.timeout)
    if baseline["killed_with_golden"]:
        sys.exit(
            "the unmutated copy fails tests/physics: "
            f"{baseline['semantic_killer'] or baseline['golden_killer']}"
        )
    print(f"baseline passes ({baseline['wall_s']} s)", flush=True)

    def one(m: Mutation) -> dict:
        result = evaluate(m, args.timeout)
        status = (
            f"killed by {result['semantic_killer']}"
            if result["killed_without_golden"]
            else ("golden only" if result["killed_by_golden"] else "SURVIVED")
        )
        print(f"{m.name:28s} {status} ({result['wall_s']} s)", flush=True)
        return result

    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(one, chosen))
    without = sum(r["killed_without_golden"] for r in results)
    with_golden = sum(r["killed_with_golden"] for r in results)
    print(
        f"score without golden {without}/{len(results)}, with golden {with_golden}/{len(results)}"
    )
    if not args.no_write:
        write_results(results, baseline, time.perf_counter() - start)


if __name__ == "__main__":
    main()
