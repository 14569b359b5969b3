"""The authority dataset through stock LeRobot: a small build opened with ``LeRobotDataset`` from
disk, ``action`` checked against the label, and one stock policy (ACT) trained a few steps by
``lerobot-train`` on it, offline.

LeRobot 0.4.4 cannot live in this project's environment (it caps torch below 2.11), so this runs
``benchmarks/tools/lerobot_roundtrip.py`` with the interpreter of a separate LeRobot environment,
given in ``BICAST_LEROBOT_PYTHON``, and skips without it:

    bash benchmarks/tools/lerobot_env.sh .venv-lerobot
    BICAST_LEROBOT_PYTHON=.venv-lerobot/bin/python python -m pytest -q tests/datasets/test_lerobot_roundtrip.py

The dataset side (``action`` = the label, the environment state, names and stats) is checked in
this environment in every run: ``test_authority.py::test_what_stock_lerobot_policies_read_and_learn``.
"""

import json
import math
import os
import subprocess
from pathlib import Path

import pytest

from bicast_sim.datasets.authority import AuthorityBuildSettings, build_authority_dataset

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "tools" / "lerobot_roundtrip.py"
LEROBOT_PYTHON = os.environ.get("BICAST_LEROBOT_PYTHON")
STEPS = 8

pytestmark = pytest.mark.skipif(
    not LEROBOT_PYTHON,
    reason="needs a LeRobot environment: BICAST_LEROBOT_PYTHON=<its python> "
    "(made by benchmarks/tools/lerobot_env.sh; lerobot 0.4.4 caps torch < 2.11, below this project's)",
)


def test_stock_lerobot_reads_the_dataset_and_trains_on_the_label(tmp_path):
    python = Path(LEROBOT_PYTHON)
    assert python.is_file(), f"BICAST_LEROBOT_PYTHON={LEROBOT_PYTHON} is not a file"
    root = tmp_path / "authority"
    build_authority_dataset(
        root, AuthorityBuildSettings(frames=150, seed=3, image_size=64, time_limit_s=2.0)
    )
    out = tmp_path / "roundtrip.json"
    # Its own environment only: nothing of this checkout on its path.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [str(python), str(SCRIPT), str(root), "--out", str(out), "--steps", str(STEPS)],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert out.is_file(), f"no result (exit {done.returncode}):\n{done.stderr[-4000:]}"
    result = json.loads(out.read_text())
    failed = {k: c for k, c in result["checks"].items() if not c["ok"]}
    assert not failed, json.dumps(failed, indent=1)[-4000:]
    assert done.returncode == 0 and result["ok"]
    assert result["versions"]["lerobot"] == "0.4.4"
    # LeRobot served the label as `action`, for every frame, and its normaliser holds the label's stats
    assert result["checks"]["action_is_the_label"]["max_abs_action_minus_label"] == 0.0
    training = result["training"]
    assert training["policy"] == "act" and training["steps_logged"] == STEPS
    assert all(math.isfinite(x) for x in training["losses"])
    assert training["output_features"] == {"action": "ACTION"}
    assert training["input_features"]["observation.environment_state"] == "ENV"
