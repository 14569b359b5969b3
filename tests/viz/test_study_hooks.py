"""``benchmark --rerun FILE.rrd --stream PORT --live web`` end to end on a one-trial study: the
recording is merged and verifies, a subscriber sees the trial, a subscriber that drops out mid-run
harms nothing, the trial also streams to a live web viewer."""

import json
import os
import signal
import socket
import subprocess
import threading
import time

import rerun as rr

from bicast_sim.study.benchmark import StudyConfig, run_study
from bicast_sim.study.protocol import study_trials
from bicast_sim.viz import rerun_twin
from bicast_sim.viz.study_hooks import study_observers


def _client(port: int, out: list, stop_after: int | None) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            sock = socket.create_connection(("127.0.0.1", port), timeout=1)
            break
        except OSError:
            time.sleep(0.05)
    sock.settimeout(60)
    buffer = b""
    with sock:
        while True:
            data = sock.recv(65536)
            if not data:
                return
            buffer += data
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                out.append(json.loads(line))
                if stop_after is not None and sum(m["type"] == "state" for m in out) >= stop_after:
                    return  # gone mid-run
                if out[-1]["type"] == "episode" and out[-1]["event"] == "end":
                    return


def test_study_records_and_streams_and_survives_a_client_leaving(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    config = StudyConfig(conditions=("fixed",), tasks=("A",), participants=1, experienced=0, seed=0)
    keys = [s.key for s in study_trials(["fixed"], ["A"], 1, 0)]
    port = rerun_twin._free_port()
    full, partial = [], []
    clients = [
        threading.Thread(target=_client, args=(port, full, None)),
        threading.Thread(target=_client, args=(port, partial, 20)),
    ]
    out, rrd = tmp_path / "study", tmp_path / "study.rrd"
    viewers_before = len(rerun_twin.VIEWERS)
    try:
        with study_observers(
            out, keys, rrd, port, live="web"
        ) as observe:  # and one live web viewer
            for c in clients:
                c.start()
            time.sleep(0.5)  # let both subscribe before the trial starts
            summary = run_study(config, out, workers=1, observe=observe)
        (viewer,) = rerun_twin.VIEWERS[viewers_before:]
        assert viewer.poll() is None, "the live viewer is still serving"
    finally:
        for process in rerun_twin.VIEWERS[viewers_before:]:
            os.killpg(process.pid, signal.SIGTERM)
            process.wait(timeout=10)
    for c in clients:
        c.join(timeout=30)
    assert summary["per_task"]["A"]["conditions"]["fixed"]["success_rate"] == 1.0
    # The stream: hello, the trial's start with its identity, every step, its end.
    assert full[0]["type"] == "hello"
    start = next(m for m in full if m["type"] == "episode" and m["event"] == "start")
    assert start == {
        "type": "episode",
        "event": "start",
        "episode": keys[0],
        "condition": "fixed",
        "task": "A",
        "participant": 0,
    }
    states = [m for m in full if m["type"] == "state"]
    assert [m["seq"] for m in states] == list(range(len(states))) and len(states) > 100
    assert full[-1]["event"] == "end" and full[-1]["success"] is True
    assert sum(m["type"] == "state" for m in partial) == 20
    # The recording: one trial, merged, verified.
    result = subprocess.run(
        [rerun_twin.rerun_executable(), "rrd", "verify", str(rrd)],
        check=False,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    recordings = rr.chunk.RrdReader(str(rrd)).recordings()
    assert [r.recording_id for r in recordings] == keys
    assert not list((out / "rerun").glob(".*partial*"))
