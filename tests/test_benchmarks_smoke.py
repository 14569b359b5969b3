"""Every script under benchmarks/ runs end to end with tiny arguments and writes its results file.

The runs are marked ``benchmark_smoke`` and left out of the default run (several minutes in all,
most of it training and trials): ``python -m pytest -m benchmark_smoke``; ``.ci/run`` runs them
after the suite. The check that every script has a tiny run is in the default run.
The numbers are not checked here (tiny runs mean nothing); that each script still runs, reads what
the library gives it today and writes its file is.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"


def run(script: str, *args, timeout: float = 900) -> str:
    """Run ``benchmarks/<script>`` from the checkout root; returns its stdout, fails with its stderr."""
    path = BENCHMARKS / script
    assert path.is_file(), f"{script} is not under benchmarks/"
    done = subprocess.run(
        [sys.executable, str(path), *map(str, args)],
        cwd=ROOT,
        # The checkout's package, whatever the venv has installed; headless rendering.
        env={**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    assert done.returncode == 0, f"{script} exited {done.returncode}:\n{done.stderr[-4000:]}"
    return done.stdout


def every_script() -> set[str]:
    return {
        str(p.relative_to(BENCHMARKS)) for p in BENCHMARKS.rglob("*.py") if p.name != "__init__.py"
    }


@pytest.fixture(scope="module")
def authority(tmp_path_factory):
    from bicast_sim.cli import main

    root = tmp_path_factory.mktemp("authority")
    args = ["--frames", "120", "--seed", "3", "--image-size", "64", "--time-limit", "2.0"]
    assert main(["dataset", "authority", "--out", str(root), *args]) == 0
    return root


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from bicast_sim.cli import main

    out = tmp_path_factory.mktemp("study")
    argv = ["benchmark", "--condition", "manual,fixed", "--task", "A", "--participants", "2"]
    argv += ["--plant", "nominal", "--perception", "truth"]  # the quickest trials
    assert main([*argv, "--experienced", "0", "--out", str(out)]) == 0
    return out


# script → its tiny arguments ({out}: a fresh folder; {authority}, {study}: the fixtures' folders).
# A script whose real run cannot be made tiny without changing what it measures is run with --list
# or --help, and says why.
TINY = {
    "speed/physics_speed.py": "--steps 100 --repeats 1 --out {out}/r.json",
    "speed/env_speed.py": "--steps 10 --frames 2 --repeats 1 --out {out}/r.json",
    "speed/planning_speed.py": "--plans 6 --out {out}/r.json",
    "speed/plugin_speed.py": "--steps 100 --repeats 1 --out {out}/r.json",
    "speed/bicast_policy_speed.py": "--steps 5 --out {out}/r.json",
    "speed/dataset_speed.py": "--frames 40 --images 10 --out {out}/r.json",
    "speed/rerun_overhead.py": "--repeats 1 --out {out}/r.json",
    "speed/speed_table.py": "--steps 100 --repeats 1 --no-bicast --out {out}/r.json",
    "speed/backend_scaling.py": "--participants 2 --workers 1 --backends local --out {out}/r.json",
    "paper/autonomy_eval.py": "--tasks A --seeds 1 --json {out}/r.json",
    "paper/tracker_accuracy.py": "--episodes 1 --time-limit 1 --size 160x120 --json {out}/r.json",
    "paper/modality_information.py": "--data {authority} --json {out}/r.json",
    "paper/policy_frame_check.py": "--data {authority} --limit 6 --out {out}/r.json",
    "paper/reward_ranking.py": "--tasks A --seeds 1 --alphas 0.3,0.9 --json {out}/r.json",
    "tools/calibrate_operators.py": "--participants 2 --workers 1 --plant nominal --out {out}/r.json",
    "tools/train_rl.py": "--kind ppo --timesteps 128 --n-envs 2 --n-steps 64 --eval-every 100000 "
    "--eval-participants 1 --tasks A --time-limit-s 1.0 --model {out}/m.zip --name r --results {out}",
    "figures/study_figure.py": "--from {study} --out {out}/r.png",
    "figures/bicast_trial_plot.py": "--task A --participant 0 --seed 1 --out {out}/r",
    "figures/teleop_screenshot.py": "--out {out} --taps 2",
    # A mutation run is the physics suite twice per mutation (minutes): list them only.
    "paper/physics_mutations.py": "--list",
    # Collecting renders and tracks ~40 seeded episodes at 800 × 600 (tens of minutes): parse only.
    "paper/fit_perception_model.py": "--help",
    # Needs rerun's viewer on a Vulkan device (Mesa lavapipe) and a recording: parse only.
    "figures/rerun_screenshot.py": "--help",
    # Runs in the separate LeRobot environment (benchmarks/tools/lerobot_env.sh), not this one:
    # parse only here; tests/datasets/test_lerobot_roundtrip.py runs it there.
    "tools/lerobot_roundtrip.py": "--help",
}
WRITES = {script: "r.png" if "figures/study" in script else "r.json" for script in TINY}
WRITES["figures/bicast_trial_plot.py"] = "r.json"
WRITES["figures/teleop_screenshot.py"] = "teleop_latency.json"
WRITES["tools/train_rl.py"] = "r_train.json"
for script in ("paper/physics_mutations.py", "paper/fit_perception_model.py"):
    WRITES[script] = None
WRITES["figures/rerun_screenshot.py"] = None
WRITES["tools/lerobot_roundtrip.py"] = None


@pytest.mark.benchmark_smoke
@pytest.mark.parametrize("script", sorted(TINY))
def test_benchmark_runs_tiny(script, tmp_path, request):
    if script == "figures/teleop_screenshot.py" and not (
        shutil.which("chromium") and shutil.which("chromedriver")
    ):
        pytest.skip("needs Debian's chromium and chromium-driver (as tests/teleop)")
    args = TINY[script]
    fixtures = {
        name: request.getfixturevalue(name)
        for name in ("authority", "study")
        if f"{{{name}}}" in args
    }
    run(script, *args.format(out=tmp_path, **fixtures).split())
    if WRITES[script]:
        result = tmp_path / WRITES[script]
        assert result.is_file() and result.stat().st_size > 0, f"{script} wrote no {result.name}"
        if result.suffix == ".json":
            json.loads(result.read_text())


@pytest.mark.benchmark_smoke
def test_network_benchmarks_and_shipping_run_tiny(authority, tmp_path):
    """network_eval trains the modality ablation (2 seeds, 1 epoch, 16 windows), then
    modality_significance scores its runs, and ship_model ships one of them (evaluated by
    ``bicast evaluate``) with its model card."""
    ne, runs, cache = tmp_path / "ne", tmp_path / "runs", tmp_path / "cache"
    common = ["--data", authority, "--cache-dir", cache]
    run(
        "paper/network_eval.py",
        *common,
        "--out",
        ne,
        "--runs",
        runs,
        "--groups",
        "modality",
        "--seeds",
        2,
        "--epochs",
        1,
        "--train-items",
        16,
    )
    assert sorted(p.name for p in ne.glob("*_s*.json"))[:2] == ["full_s0.json", "full_s1.json"]
    report = tmp_path / "ms.md"
    run("paper/modality_significance.py", *common, "--results", ne, "--runs", runs, "--out", report)
    assert report.is_file() and report.with_suffix(".json").is_file()
    from bicast_sim.cli import main

    evaluation, dest = tmp_path / "eval", tmp_path / "shipped"
    checkpoint = runs / "full_s0" / "best.pt"
    argv = ["evaluate", "--checkpoint", checkpoint, "--data", authority, "--split", "test"]
    assert main([*map(str, argv), "--out", str(evaluation)]) == 0
    run(
        "tools/ship_model.py",
        "--run",
        runs / "full_s0",
        "--eval",
        evaluation / "eval_test.json",
        "--train-command",
        "tiny",
        "--eval-command",
        "tiny",
        "--dest",
        dest,
    )
    assert any(dest.glob("*.pt")) and any(dest.glob("*.md"))


def test_every_benchmark_script_has_a_smoke_run():
    # In the default run (it only lists files): a new script without a tiny run fails here.
    covered = set(TINY) | {
        "paper/network_eval.py",
        "paper/modality_significance.py",
        "tools/ship_model.py",
    }
    assert every_script() == covered
