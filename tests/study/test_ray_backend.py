"""``benchmark --backend ray`` and ``dataset authority --backend ray``: against a Ray head on
127.0.0.1, the same trials.csv byte for byte as the local runner, resumable, with one progress tick
per trial; the same dataset files as a local build."""

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import bicast_sim
from bicast_sim.cli import main
from bicast_sim.study.benchmark import StudyConfig, run_study

ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'bicast-sim[ray]')")

ARGS = ["--condition", "manual,fixed", "--task", "A", "--participants", "2"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_head(tmp_path_factory):
    """A two-CPU Ray head on 127.0.0.1, its workers importing this checkout's bicast_sim; stopped
    (by its process) after the module. Token authentication off for this short-lived local head,
    in it and in this process alike (else each would pick up whatever token ~/.ray holds, or make
    one, and this process's Ray reads its mode once)."""
    auth = {"RAY_AUTH_MODE": "disabled"}
    saved = {k: os.environ.get(k) for k in auth}
    os.environ.update(auth)
    ray_cli = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
    port = _free_port()
    root = Path(bicast_sim.__file__).resolve().parents[1]
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
    }
    log = (tmp_path_factory.mktemp("ray") / "head.log").open("w")
    head = subprocess.Popen(
        [
            ray_cli,
            "start",
            "--head",
            f"--port={port}",
            "--num-cpus=2",
            "--include-dashboard=false",
            "--disable-usage-stats",
            "--block",
        ],
        # A loaded machine can take longer than Ray's default to bring the node's agents up.
        env={**env, "RAY_agent_register_timeout_ms": "180000", "PYTHONUNBUFFERED": "1"},
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    deadline = time.monotonic() + 240
    while "Ray runtime started" not in Path(log.name).read_text():
        if head.poll() is not None or time.monotonic() > deadline:
            head.kill()
            pytest.fail(f"the Ray head did not start: {Path(log.name).read_text()[-2000:]}")
        time.sleep(0.5)
    yield f"127.0.0.1:{port}"
    head.terminate()  # --block: the head stops the processes it started
    try:
        head.wait(timeout=60)
    except subprocess.TimeoutExpired:
        head.kill()
    log.close()
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def test_ray_matches_local_byte_for_byte_and_resumes(ray_head, tmp_path):
    local, remote = tmp_path / "local", tmp_path / "ray"
    assert main(["benchmark", *ARGS, "--workers", "2", "--out", str(local)]) == 0
    assert (
        main(["benchmark", *ARGS, "--backend", "ray", "--address", ray_head, "--out", str(remote)])
        == 0
    )
    expected = (local / "trials.csv").read_bytes()
    assert (remote / "trials.csv").read_bytes() == expected
    assert sorted(p.name for p in (remote / "trials").iterdir()) == sorted(
        p.name for p in (local / "trials").iterdir()
    )
    # Interrupted: one trial lost. The resumed run computes only that one, with a tick per trial.
    victim = sorted((remote / "trials").glob("*.json"))[1]
    victim.unlink()
    ticks = []
    config = StudyConfig(conditions=("manual", "fixed"), tasks=("A",), participants=2)
    run_study(config, remote, progress=ticks.append, backend="ray", address=ray_head)
    assert ticks == [1, 1, 1, 1] and victim.is_file()
    assert (remote / "trials.csv").read_bytes() == expected


def test_ray_backend_refusals(tmp_path, capsys):
    config = StudyConfig(conditions=("fixed",), tasks=("A",), participants=1, experienced=0)
    with pytest.raises(ValueError, match="backend must be one of"):
        run_study(config, tmp_path / "a", backend="dask")
    with pytest.raises(ValueError, match="an address is for --backend ray"):
        run_study(config, tmp_path / "b", address="127.0.0.1:1")
    with pytest.raises(ValueError, match="need --backend local"):
        run_study(config, tmp_path / "c", backend="ray", observe=lambda spec: None)
    # Nothing listens on the port: one clear line, exit status 2.
    port = _free_port()
    args = ["--condition", "fixed", "--task", "A", "--participants", "1", "--backend", "ray"]
    assert (
        main(["benchmark", *args, "--address", f"127.0.0.1:{port}", "--out", str(tmp_path / "d")])
        == 2
    )
    assert "Ray cluster at 127.0.0.1" in capsys.readouterr().err


def test_dataset_build_on_ray_equals_the_local_build(ray_head, tmp_path):
    """The authority dataset built by Ray tasks on the head holds the same files, byte for byte
    (parquet, stats, the frames' video), as the one built by local processes."""
    tiny = ["--frames", "60", "--seed", "5", "--image-size", "48", "--time-limit", "1.5"]
    local, remote = tmp_path / "local", tmp_path / "ray"
    assert main(["dataset", "authority", *tiny, "--workers", "2", "--out", str(local)]) == 0
    argv = ["dataset", "authority", *tiny, "--backend", "ray", "--address", ray_head]
    assert main([*argv, "--out", str(remote)]) == 0
    files = sorted(p.relative_to(local) for p in local.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(remote) for p in remote.rglob("*") if p.is_file())
    differ = [
        str(f)
        for f in files
        if f.name != "info.json" and (local / f).read_bytes() != (remote / f).read_bytes()
    ]
    assert not differ, differ
    import json

    def settings(root):  # info.json differs in the build time only
        info = json.loads((root / "meta" / "info.json").read_text())
        info["bicast"].pop("build_seconds")
        return info

    assert settings(local) == settings(remote)
    with pytest.raises(ValueError, match="an address is for --backend ray"):
        from bicast_sim.datasets.authority import AuthorityBuildSettings, build_authority_dataset

        build_authority_dataset(tmp_path / "x", AuthorityBuildSettings(), address="127.0.0.1:1")
