"""Human trials as demonstrations: a study folder of ``bicast session`` exported to the authority
dataset's LeRobot v3.0 layout (``datasets.authority``), so the network's loader
(``AuthorityWindows``) and LeRobot read people's episodes as they read the synthetic ones.

    bicast session-export --from study_people --out data/people_authority

A trial's log keeps what each control step applied (u_robot, u_human, α, grip), not the images, so
each trial is **replayed**: a fresh ``NavigateEnv`` on the trial's plant (drawn again as the
session drew it) reset with the trial's seed and driven by
``blend(u_robot, u_human, α)`` step by step reproduces it exactly (MuJoCo is deterministic; the
replay checks every step's robot pose against the log and refuses a trial that diverges). On the
replay each frame gets what the dataset holds for a synthetic episode: the policy camera's image,
the FSR features (the intent pipeline over the logged grip), the safety metrics [IoU, d_min], the
state, the α that drove the next step (``driver.alpha``; the last frame repeats the last α) and the
oracle's labels (three synthetic annotators, seeded per trial as the dataset seeds them; their mean
is ``label.alpha`` and ``action``, as in the dataset's format 2).

Splits as the dataset's: tasks A and C train, task B's trials alternate between val and test.
Episode entries record ``driver`` = "person:<condition>", the participant's enrolment index, the
trial index in the session, success and contacts.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bicast_sim.authority.oracle import annotate, annotation_factors
from bicast_sim.control.blending import blend
from bicast_sim.datasets.authority import TASKS, open_authority_info, write_dataset
from bicast_sim.datasets.authority.build import SHARD_STREAMS
from bicast_sim.datasets.common import BuildManifest, save_shard_npz, seed_for
from bicast_sim.env import NavigateEnv
from bicast_sim.operators.fsr import FsrCalibration, IntentPipeline
from bicast_sim.render.occlusion import visible_iou
from bicast_sim.render.policy_frames import policy_frame
from bicast_sim.study.benchmark import StudyConfig, trial_plant
from bicast_sim.study.protocol import TrialSpec
from bicast_sim.study.store import stored_rows
from bicast_sim.teleop.devices import OVERRIDE_GRIP_N, REST_GRIP_N
from bicast_sim.teleop.live import TeleopError

DEMO_FORMAT = "bicast-session-demonstrations"


class ReplayError(TeleopError):
    """A recorded trial that does not replay to its own log (or cannot be read)."""


@dataclass(frozen=True)
class DemonstrationSettings:
    """What ``datasets.authority``'s writer needs of the build settings, for an export: whole
    trials are kept (each stream's budget is its frames), images at ``image_size``."""

    source: str
    image_size: int
    totals: tuple[tuple[str, int], ...]  # per stream: frames
    full_size: None = None

    def budgets(self) -> dict[str, int]:
        return {"A": 0, "C": 0, "B/val": 0, "B/test": 0} | dict(self.totals)

    def as_dict(self) -> dict:
        return {"kind": DEMO_FORMAT, "source": self.source, "image_size": self.image_size}


def replay_trial(
    row: dict, log: dict, phantom, image_size: int, plant="nominal", atol_mm: float = 1e-9
) -> dict:
    """Replay one trial on its ``plant`` (what ``NavigateEnv`` takes); returns the shard arrays of
    ``datasets.authority`` (one entry per frame: the reset state, then the state after each step)."""

    steps = len(log["alpha"])
    env = NavigateEnv(
        task=row["task"],
        phantom=phantom,
        left_arm_over=row["left_arm_over"],
        image_size=(image_size, image_size),
        plant=plant,
        antialiasing=False,  # policy frames as the study's trials render them (render.policy_frames)
    )
    pipeline = IntentPipeline(FsrCalibration((REST_GRIP_N,) * 2, (OVERRIDE_GRIP_N,) * 2))
    label_rng = np.random.default_rng(seed_for(int(row["seed"]), 2))
    rows: dict[str, list] = {k: [] for k in SHARD_STREAMS}
    try:
        _, info = env.reset(seed=int(row["seed"]))
        features = np.zeros((2, 3))
        for k in range(steps + 1):
            iou = visible_iou(env.twin)
            rows["frames"].append(policy_frame(env))
            rows["fsr"].append(features.reshape(6))
            rows["safety"].append([iou, info["wall_distance_mm"]])
            rows["state"].append(
                [
                    *info["robot_pose"],
                    *np.asarray(info["tips"]).reshape(6),
                    info["goal_distance_mm"],
                ]
            )
            rows["sim_time_s"].append([info["time_s"]])
            rows["contact"].append([float(info["contact"])])
            rows["environment_state"].append([*rows["fsr"][-1], *rows["safety"][-1]])
            # the α the session applied (`driver.alpha`; the dataset's `action` is the label)
            rows["action"].append(log["alpha"][min(k, steps - 1)])
            task = env.task
            factors = annotation_factors(
                task.phantom, task.route, info["robot_pose"], float(np.clip(iou, 0, 1))
            )
            labels = annotate(factors, label_rng)
            rows["label_alpha"].append(labels.mean(axis=0))
            rows["label_annotators"].append(labels.reshape(6))
            if k == steps:
                break
            command = blend(log["u_robot"][k], log["u_human"][k], log["alpha"][k]).command
            _, _, _, _, info = env.step(command.reshape(-1))
            error = np.abs(info["robot_pose"] - log["robot_pose"][k]).max()
            if not error <= atol_mm:
                raise ReplayError(
                    f"trial p{row['participant']:02d} {row['condition']} {row['task']}: the replay "
                    f"leaves the log at step {k} (pose off by {error:.3g}); is the trial from "
                    "another version of bicast_sim?"
                )
            features = pipeline.update(log["grip_N"][k]).features
    finally:
        env.close()
    return {
        k: np.asarray(v, dtype=np.uint8 if k == "frames" else np.float32) for k, v in rows.items()
    }


def export_demonstrations(study_dir, out, image_size: int = 224, only_success: bool = False):
    """Export every trial of the session folder ``study_dir`` into a new authority dataset ``out``;
    returns its ``meta/info.json``. ``only_success``: leave out trials that missed the goal."""

    study_dir, out = Path(study_dir), Path(out)
    start = time.perf_counter()
    meta_path = study_dir / "study.json"
    if not meta_path.is_file():
        raise TeleopError(f"{study_dir} is not a study folder (no study.json)")
    meta = json.loads(meta_path.read_text())
    if meta.get("operators") != "people":
        raise TeleopError(f"{study_dir} holds no session with people (study.json: {meta})")
    if out.exists() and any(out.iterdir()):
        raise TeleopError(f"{out} is not empty: export into a new folder")
    rows = stored_rows(study_dir)  # the rows whose trial files check out (study.store)
    rows = [r for r in rows if r.get("success") or not only_success]
    if not rows:
        raise TeleopError(f"{study_dir} holds no finished trial to export")
    tasks = meta["tasks"]
    study = StudyConfig(
        conditions=tuple(meta["conditions"]),
        tasks=tuple(tasks),
        participants=1,
        experienced=0,
        seed=meta["seed"],
        phantom=meta.get("phantom"),
        plant=meta.get("plant", "nominal"),
    )

    other = sorted({r["task"] for r in rows} - set(TASKS))
    if other:
        raise TeleopError(
            f"the authority dataset holds the paper's tasks {TASKS}; {study_dir} has trials on {other}"
        )
    manifest = BuildManifest(out, "authority-demonstrations", 1, {"source": str(study_dir)})
    manifest.shard_dir.mkdir(parents=True, exist_ok=True)
    selected: dict[str, list[str]] = {"A": [], "C": [], "B/val": [], "B/test": []}
    totals: dict[str, int] = dict.fromkeys(selected, 0)
    for row in sorted(rows, key=lambda r: (r["participant"], r["order"], tasks.index(r["task"]))):
        key = TrialSpec(
            row["participant"], row["condition"], row["task"], row["order"], row["seed"]
        ).key
        with np.load(study_dir / "trials" / f"{key}.npz") as z:
            log = {k: z[k] for k in z.files}
        spec = TrialSpec(
            row["participant"], row["condition"], row["task"], row["order"], row["seed"]
        )
        plant = trial_plant(study, spec)  # the rig the trial ran on, drawn again
        arrays = replay_trial(row, log, meta.get("phantom"), image_size, plant)
        filename = f"episode-{key}.npz"
        save_shard_npz(manifest.shard_dir / filename, arrays)
        manifest.add(
            key,
            filename,
            {
                "count": len(arrays["frames"]),
                "task": row["task"],
                "driver": f"person:{row['condition']}",
                "participant": int(row["participant"]),
                "trial_index": int(row["order"]) * len(tasks) + tasks.index(row["task"]),
                "success": bool(row["success"]),
                "collisions": int(row["collisions"]),
                "duration_s": float(log["time_s"][-1]),
            },
        )
        stream = row["task"] if row["task"] in ("A", "C") else None
        if stream is None:  # task B: val and test in turn
            stream = "B/val" if len(selected["B/val"]) <= len(selected["B/test"]) else "B/test"
        selected[stream].append(key)
        totals[stream] += len(arrays["frames"])
    settings = DemonstrationSettings(str(study_dir), image_size, tuple(totals.items()))
    # The authority dataset's own writer (parquet, lossless video, stats, info.json last).
    write_dataset(out, manifest, settings, selected, build_seconds=time.perf_counter() - start)
    manifest.remove()
    return open_authority_info(out)
