"""The ``benchmark`` study: synthetic participants × conditions × tasks, metrics and statistics.

    benchmark --condition all --task all --participants 8 --seed 0 --out study/ --workers 2
    benchmark --condition fixed,oracle --task C --out study_c/
    benchmark --condition mypkg.mymodule:MyPolicy --phantom my.toml --task X --out mine/
    benchmark --backend ray --address HEAD:6379 --participants 200 --out big/   # a Ray cluster

Writes ``DIR/trials.csv`` (a row per trial), ``DIR/summary.json`` (per condition and task: mean and SD
of each metric, success rate; Friedman, Kendall's W and Bonferroni-corrected Wilcoxon pairs when
several conditions ran) and ``DIR/report.md`` (the paper-style tables). Each finished trial is stored
at once under ``DIR/trials/`` (metrics as JSON, trajectory as .npz, written atomically), so an
interrupted run resumes where it stopped; results do not depend on ``--workers`` or ``--backend``.
"""

from __future__ import annotations

import contextlib
import csv
import math
import multiprocessing
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from bicast_sim.authority.guard import call_with_timeout
from bicast_sim.fileio import atomic_path, atomic_write_json, atomic_write_text
from bicast_sim.operators.population import OperatorParams
from bicast_sim.perception.estimators import ESTIMATORS
from bicast_sim.physics.plant import NOMINAL as NOMINAL_PLANT
from bicast_sim.physics.plant import PLANT_MODES, plant_for
from bicast_sim.study.headroom import (
    CONSTANT_PREFIX,
    NAMED_CONSTANTS,
    constant_alpha,
    headroom,
    headroom_report,
    sweep_conditions,
)
from bicast_sim.study.metrics import METRIC_LABELS, smoothness_scores
from bicast_sim.study.paper import effect_directions, effect_report
from bicast_sim.study.protocol import TrialSpec, study_trials, trial_seed
from bicast_sim.study.stats import comparison_summary
from bicast_sim.study.store import (
    FORMAT_VERSION,
    check_keys,
    json_default,
    load_trial,
    prepare_folder,
    remove_stale_partials,
    save_trial,
    strict_json,
    write_failed,
)
from bicast_sim.study.trial import check_policy_timeout

# The available conditions ("all"): the paper's four (bicast: the shipped network, policies/) and the
# privileged oracle reference.
CONDITIONS = ("manual", "fixed", "discrete", "bicast", "oracle")
# The related-work schemes (bicast_sim.authority.baselines), named one by one or as the group
# ``related-work``; not in "all", which stays the paper's conditions and the oracle.
RELATED_WORK = ("zhong", "li", "raphalen")
# The learned baselines (bicast_sim.authority.learned: stable-baselines3 PPO policies shipped in
# policies/, the ``rl`` extra), one by one or as the group ``learned``; not in "all" either.
LEARNED = ("ppo", "mao")
UNAVAILABLE: dict[str, str] = {}
TASKS = ("A", "B", "C")
METRICS = (
    "completion_time_s",
    "path_length_cm",
    "avg_speed_cm_s",
    "collisions",
    "smoothness",
    "success",
)
PROXIES = ("corrective_effort_mm_s", "override_grip_time_s")
BACKENDS = ("local", "ray")
# The per-step limit of a policy call (s): generous (the shipped network takes ~10 ms, its first call
# with the import of torch a few seconds on a loaded 2-core machine); a policy that never returns
# fails its trial instead of hanging the study.
DEFAULT_POLICY_TIMEOUT_S = 60.0
# Bounds against a typo that would allocate millions of trials or processes before anything runs;
# far above the paper's 12 participants and any machine's cores.
MAX_PARTICIPANTS = 1000
MAX_WORKERS = 256


@dataclass(frozen=True)
class StudyConfig:
    conditions: tuple[str, ...]
    tasks: tuple[str, ...]
    participants: int = 8
    experienced: int = 2
    seed: int = 0
    phantom: str | None = None
    # The population's nominal operator (the calibrated defaults; the calibration script varies it).
    nominal_operator: OperatorParams = OperatorParams()
    # What the pilot and the policies see of the robot: "truth", "tracker" (RGB tracking, renders
    # every step) or "model" (the perception model fitted to the tracker), perception.estimators.
    perception: str = "model"
    # The physics each trial runs on: "nominal" (the model itself) or "randomized" (a plant drawn
    # per participant and task, the same under every condition: physics.plant.PlantRanges).
    plant: str = "randomized"

    def __post_init__(self) -> None:
        if self.plant not in PLANT_MODES:
            raise ValueError(f"plant must be one of {PLANT_MODES}, got {self.plant!r}")
        if self.perception not in ESTIMATORS:
            raise ValueError(f"perception must be one of {ESTIMATORS}, got {self.perception!r}")
        for c in self.conditions:
            if not isinstance(c, str):
                raise TypeError(f"a condition is a name, got {c!r}")
            if c in UNAVAILABLE:
                raise ValueError(f"condition {c!r} is unavailable: {UNAVAILABLE[c]}")
            if not _known_condition(c):
                raise ValueError(
                    f"unknown condition {c!r}: use "
                    f"{', '.join(CONDITIONS + RELATED_WORK + LEARNED)}, 'all', "
                    "'fixed-sweep', 'related-work', 'learned', "
                    "a constant authority 'alpha0.3' (α in [0, 1]) or 'package.module:Class'"
                )
        _canonical_lists(self)
        if not all(
            isinstance(v, int) and not isinstance(v, bool)
            for v in (self.participants, self.experienced, self.seed)
        ):
            raise ValueError(
                "participants, experienced and seed must be integers, got "
                f"{self.participants!r}, {self.experienced!r}, {self.seed!r}"
            )
        if not 0 <= self.seed < 2**63:
            raise ValueError(f"seed must be in [0, 2**63), got {self.seed}")
        if self.participants > MAX_PARTICIPANTS:
            raise ValueError(
                f"participants must be ≤ {MAX_PARTICIPANTS}, got {self.participants} "
                "(a bound against typos; run several studies with other --seed for more)"
            )
        if self.participants < 1 or not 0 <= self.experienced <= self.participants:
            raise ValueError(
                f"need ≥ 1 participants and 0 ≤ experienced ≤ participants, got {self.participants}, {self.experienced}"
            )


def _canonical_lists(config: StudyConfig) -> None:
    """Each task as the phantom's target label (``a``, ``1`` and ``easy`` are all ``A``) and each
    constant condition in one spelling (``alpha0.30`` is ``alpha0.3``, ``alpha0`` is ``manual``,
    ``alpha0.5`` is ``fixed``), before any seed is derived
    from them; a name given twice, under any spelling, is refused."""
    from bicast_sim.env.tasks import resolve_task

    if isinstance(config.tasks, str) or isinstance(config.conditions, str):
        raise TypeError("conditions and tasks must be sequences of names, not one string")
    tasks = tuple(resolve_task(t, config.phantom).target for t in config.tasks)
    conditions = tuple(_canonical_condition(c) for c in config.conditions)
    for what, given, canonical in (
        ("task", config.tasks, tasks),
        ("condition", config.conditions, conditions),
    ):
        if not canonical:
            raise ValueError(f"a study needs at least one {what}")
        for name in dict.fromkeys(canonical):
            spellings = [g for g, c in zip(given, canonical) if c == name]
            if len(spellings) > 1:
                raise ValueError(
                    f"{what} {name!r} is listed {len(spellings)} times "
                    f"({', '.join(map(repr, spellings))}); name each {what} once"
                )
    object.__setattr__(config, "tasks", tasks)
    object.__setattr__(config, "conditions", conditions)


def _canonical_condition(condition) -> str:
    if not isinstance(condition, str):
        raise TypeError(f"a condition is a name, got {condition!r}")
    alpha = constant_alpha(condition)
    if alpha is None:
        return condition
    named = {v: k for k, v in NAMED_CONSTANTS.items()}  # α = 0 is manual, 0.5 fixed
    return named.get(alpha, f"{CONSTANT_PREFIX}{alpha + 0.0!r}")  # -0.0 is 0.0


# Condition groups: ``fixed-sweep`` is the headroom study (constant α 0–0.9, oracle, bicast);
# ``related-work`` the three related-work schemes; ``learned`` the learned baselines.
CONDITION_GROUPS = {
    "fixed-sweep": sweep_conditions(),
    "related-work": RELATED_WORK,
    "learned": LEARNED,
}


def parse_list(value: str, available: tuple[str, ...], what: str) -> tuple[str, ...]:
    """A comma-separated list; ``all`` alone is ``available``; for conditions, a group name
    (``fixed-sweep``) stands for its conditions in place."""
    items = tuple(v.strip() for v in value.split(",") if v.strip())
    if not items:
        raise ValueError(f"no {what} given")
    if items == ("all",):
        return available
    if what == "condition":
        items = tuple(c for item in items for c in CONDITION_GROUPS.get(item, (item,)))
    return items


def _known_condition(c: str) -> bool:
    alpha = constant_alpha(c)
    if alpha is not None:
        return 0.0 <= alpha <= 1.0
    return c in CONDITIONS or c in RELATED_WORK or c in LEARNED or ":" in c


# ----------------------------------------------------------------------------------------- trials
def _policy(condition: str, task):
    from bicast_sim.authority import load_policy

    if condition == "oracle":
        return load_policy("oracle", phantom=task.phantom, route=task.route)
    if (
        condition == "bicast"
    ):  # the shipped small network (bicast_sim.resources: policies/bicast_small.pt)
        from bicast_sim.network.policy import BicastPolicy

        return BicastPolicy()
    if condition in LEARNED:  # they observe the goal, which the trial's context does not hold
        return load_policy(condition, goal_mm=task.goal_mm)
    alpha = constant_alpha(condition)
    if alpha is not None and condition not in ("manual", "fixed"):
        return load_policy("fixed", alpha=alpha)
    return load_policy(condition)


def trial_row(
    spec: TrialSpec,
    result,
    experienced: bool,
    perception: str = "truth",
    plant: str = "nominal",
    plant_row: dict | None = None,
) -> dict:
    """The ``trials.csv`` row of a finished trial (``study.trial.TrialResult``): the spec, who and
    how (``experienced``, ``left_arm_over``, the policies' ``perception``, the ``plant`` mode and
    its ``plant_*`` columns, ``PlantParams.row()``), the metrics (LDLJ; ``smoothness`` is added
    across the trials compared) and the workload proxies. Synthetic and human trials share it."""
    m = result.metrics
    row = {
        **asdict(spec),
        "experienced": bool(experienced),
        "left_arm_over": result.left_arm_over,
        "perception": perception,
        "plant": plant,
    }
    for k in ("completion_time_s", "path_length_cm", "avg_speed_cm_s", "collisions", "ldlj"):
        row[k] = getattr(m, k)
    row["success"] = m.success
    row["corrective_effort_mm_s"] = result.corrective_effort_mm_s
    row["override_grip_time_s"] = result.override_grip_time_s
    row.update(NOMINAL_PLANT.row() if plant_row is None else plant_row)
    return row


def run_one(
    config: StudyConfig,
    spec: TrialSpec,
    observers=(),
    policy_timeout_s: float = DEFAULT_POLICY_TIMEOUT_S,
) -> dict:
    """Run one trial and return its record (metrics, proxies and the trajectory arrays);
    ``observers`` see every step (``run_trial``). A policy call over ``policy_timeout_s`` fails
    the trial: its row's ``failure`` says so, its metrics are NaN."""
    from bicast_sim.env import NavigateEnv
    from bicast_sim.env.arm_assignment import arm_assignment_for
    from bicast_sim.operators.fsr import FsrCalibration
    from bicast_sim.operators.human import SyntheticOperator
    from bicast_sim.operators.population import draw_population
    from bicast_sim.study.trial import run_trial

    params = draw_population(
        config.participants, config.experienced, seed=config.seed, nominal=config.nominal_operator
    )[spec.participant]
    left_over = arm_assignment_for(spec.task, config.phantom)
    env = NavigateEnv(
        task=spec.task,
        phantom=config.phantom,
        left_arm_over=left_over,
        plant=trial_plant(config, spec),
        magnetic_info=False,  # trials never read the wrench; it would cost ~10 % of a trial
        antialiasing=False,  # policy frames without MSAA (render.policy_frames: as the datasets)
    )
    # Trials count per participant in protocol order: learning across the session.
    trial_index = spec.order * len(config.tasks) + config.tasks.index(spec.task)
    operator = SyntheticOperator(
        params,
        env.task.route,
        env.nominal_config,
        env.control_dt_s,
        trial_index=trial_index,
        seed=spec.seed,
        left_over=left_over,
    )
    calibration = FsrCalibration((params.grip_baseline_N,) * 2, (params.override_grip_N,) * 2)
    result = run_trial(
        env,
        operator,
        call_with_timeout(_policy, policy_timeout_s, spec.condition, env.task),
        calibration,
        seed=spec.seed,
        observers=observers,
        perception=config.perception,
        policy_timeout_s=policy_timeout_s,
    )
    row = trial_row(
        spec,
        result,
        experienced=bool(params.experienced),
        perception=config.perception,
        plant=config.plant,
        plant_row=env.plant.row(),
    )
    row["failure"] = result.failure or ""
    return {"row": row, "log": result.log}


def trial_plant(config: StudyConfig, spec: TrialSpec):
    """The trial's plant: drawn from (study seed, participant, task) alone, so that every condition
    of one participant and task runs on the same rig (common random numbers: the paired tests
    compare conditions, not plants)."""
    if config.plant == "nominal":
        return NOMINAL_PLANT
    from bicast_sim.env.tasks import resolve_task

    n_vessels = len(resolve_task(spec.task, config.phantom).phantom.spec.vessels)
    return plant_for(
        config.plant, trial_seed(config.seed, spec.participant, "plant", spec.task), n_vessels
    )


def _worker(args) -> tuple[str, dict]:
    config, spec, out, observe, policy_timeout_s = args
    # observe(spec): a context manager giving the trial's observers (bicast_sim.viz.study_hooks).
    with observe(spec) if observe is not None else contextlib.nullcontext(()) as observers:
        record = run_one(config, spec, observers, policy_timeout_s=policy_timeout_s)
    save_trial(Path(out), spec, record)
    return spec.key, record["row"]


def run_study(
    config: StudyConfig,
    out: str | Path,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    observe=None,
    backend: str = "local",
    address: str | None = None,
    force: bool = False,
    policy_timeout_s: float = DEFAULT_POLICY_TIMEOUT_S,
) -> dict:
    """Run (or resume) the study into ``out``; returns the summary. ``observe`` (picklable, optional):
    ``observe(spec)`` is a context manager giving each trial's step observers (rerun, stream).

    ``backend``: "local" (``workers`` processes here) or "ray" (trials as Ray tasks on the cluster
    at ``address``, or on a Ray instance of ``workers`` CPUs started here: ``study.ray_backend``);
    the results are the same.

    ``out`` must be new, empty or a study of the same settings; a folder of other files needs
    ``force`` (``study.store``). A policy call that takes longer than ``policy_timeout_s`` (per
    control step; ``math.inf``: no limit) fails its trial (the row's ``failure`` says why, its
    metrics are NaN) and the study goes on; the timeout is not a setting of the study (resuming
    with another one keeps the trials done)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "ray" and observe is not None:
        raise ValueError("step observers (--rerun, --stream, --live) need --backend local")
    if address is not None and backend != "ray":
        raise ValueError("an address is for --backend ray")
    out = Path(out)
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"--workers must be an integer in [1, {MAX_WORKERS}], got {workers!r}")
    check_policy_timeout(policy_timeout_s)
    meta = {"format_version": FORMAT_VERSION, **asdict(config)}
    if config.perception == "truth":  # studies from before the option stay resumable
        meta.pop("perception")
    if config.plant == "nominal":
        meta.pop("plant")
    specs = study_trials(
        list(config.conditions), list(config.tasks), config.participants, config.seed
    )
    check_keys(specs)
    prepare_folder(out, meta, force=force)
    remove_stale_partials(out)
    rows: dict[str, dict] = {}
    todo = []
    for spec in specs:
        done = load_trial(out, spec)
        if done is None:
            todo.append(spec)
        else:
            rows[spec.key] = done
            if progress:
                progress(1)
    if backend == "ray":
        from bicast_sim.study import ray_backend

        def store(spec: TrialSpec, record: dict) -> None:
            save_trial(out, spec, record)
            rows[spec.key] = record["row"]
            if progress:
                progress(1)

        ray_backend.run_trials(run_one, config, todo, store, address=address, workers=workers)
    elif workers > 1 and len(todo) > 1:
        # "spawn": workers start clean (no inherited MuJoCo or OpenGL state).
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            for key, row in pool.imap_unordered(
                _worker, [(config, s, str(out), observe, policy_timeout_s) for s in todo]
            ):
                rows[key] = row
                if progress:
                    progress(1)
    else:
        for spec in todo:
            rows[spec.key] = _worker((config, spec, str(out), observe, policy_timeout_s))[1]
            if progress:
                progress(1)
    return write_results(out, [rows[s.key] for s in specs], config)


def write_results(out: str | Path, rows: list[dict], config: StudyConfig) -> dict:
    """Write ``trials.csv``, ``summary.json`` and ``report.md`` of ``rows`` (trial rows in protocol
    order) into ``out``; returns the summary."""
    out = Path(out)
    _add_smoothness(rows)
    _write(out / "trials.csv", lambda p: _write_csv(p, rows))
    summary = summarise(rows, config)
    text = report(summary)
    constants = [c for c in config.conditions if constant_alpha(c) is not None]
    contexts = [c for c in config.conditions if constant_alpha(c) is None]
    directions = effect_directions(rows)
    if directions is not None:
        summary["paper_effects"] = directions
        text += "\n" + effect_report(directions)
    if len(constants) >= 2 and contexts and config.participants >= 2:
        summary["headroom"] = headroom(rows, config.tasks, config.participants)
        text += "\n" + headroom_report(summary["headroom"])
    failed = [r for r in rows if r.get("failure")]
    if failed:
        summary["failed_trials"] = [
            {k: r[k] for k in ("condition", "task", "participant", "failure")} for r in failed
        ]
        text += f"\n{len(failed)} trial(s) failed, their metrics left out: see summary.json.\n"
    _write(out / "summary.json", lambda p: atomic_write_json(p, strict_json(summary), json_default))
    _write(out / "report.md", lambda p: atomic_write_text(p, text))
    return summary


def _write(path: Path, write) -> None:
    try:
        write(path)
    except OSError as exc:
        raise write_failed(path, exc) from None


def _add_smoothness(rows: list[dict]) -> None:
    """Smoothness: LDLJ min–max normalised across the trials compared (per task, all conditions)."""
    for task in {r["task"] for r in rows}:
        group = [r for r in rows if r["task"] == task]
        ldlj = np.array([r["ldlj"] for r in group], dtype=float)
        finite = np.isfinite(ldlj)
        scores = np.full(len(group), np.nan)
        if finite.any():
            scores[finite] = smoothness_scores(ldlj[finite])
        for r, s in zip(group, scores):
            r["smoothness"] = float(s)


def _write_csv(path: Path, rows: list[dict]) -> None:
    fields = list(dict.fromkeys(k for r in rows for k in r))  # rows of older trials may lack some
    with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, restval="")
        writer.writeheader()
        writer.writerows(rows)


# ----------------------------------------------------------------------------------------- summary
def summarise(rows: list[dict], config: StudyConfig) -> dict:
    out: dict = {
        "conditions": list(config.conditions),
        "tasks": list(config.tasks),
        "participants": config.participants,
        "per_task": {},
    }
    for task in config.tasks:
        task_rows = [r for r in rows if r["task"] == task]
        per_condition = {}
        for c in config.conditions:
            cr = sorted(
                (r for r in task_rows if r["condition"] == c), key=lambda r: r["participant"]
            )
            stats = {}
            for metric in (*METRICS, *PROXIES):
                values = np.array([float(r[metric]) for r in cr], dtype=float)
                stats[metric] = {
                    "mean": _nan_none(np.nanmean(values)),
                    "sd": _nan_none(np.nanstd(values, ddof=1) if len(values) > 1 else 0.0),
                }
            stats["success_rate"] = float(np.mean([r["success"] for r in cr]))
            per_condition[c] = stats
        entry = {"conditions": per_condition}
        if len(config.conditions) >= 2 and config.participants >= 2:
            entry["statistics"] = _statistics(task_rows, config)
        out["per_task"][task] = entry
    return out


def _nan_none(x) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def _statistics(task_rows: list[dict], config: StudyConfig) -> dict:
    # Paired tests need every condition of a participant: those still missing one (a real
    # participant part-way through a session) are left out until they finish.
    done = {(r["participant"], r["condition"]) for r in task_rows}
    complete = sorted(
        p
        for p in {r["participant"] for r in task_rows}
        if all((p, c) in done for c in config.conditions)
    )
    if len(complete) < 2:
        return {}
    stats = {}
    for metric in (
        "completion_time_s",
        "path_length_cm",
        "avg_speed_cm_s",
        "collisions",
        "smoothness",
    ):
        table = np.array(
            [
                [
                    float(
                        next(
                            r[metric]
                            for r in task_rows
                            if r["participant"] == p and r["condition"] == c
                        )
                    )
                    for c in config.conditions
                ]
                for p in complete
            ]
        )
        if not np.all(np.isfinite(table)):
            stats[metric] = {"note": "not computed: a trial has no finite value"}
            continue
        entry = comparison_summary(table, config.conditions)
        stats[metric] = entry
    return stats


LABELS = METRIC_LABELS


def report(summary: dict) -> str:
    lines = ["# Synthetic study: objective metrics", ""]
    lines.append(
        f"{summary['participants']} synthetic participants; conditions: {', '.join(summary['conditions'])}. Mean ± SD per condition."
    )
    lines.append(
        "Workload proxies (not NASA-TLX): corrective effort (mm/s of command change), override-grip time (s)."
    )
    for task, entry in summary["per_task"].items():
        lines += [
            "",
            f"## Task {task}",
            "",
            "| condition | " + " | ".join(LABELS.values()) + " | effort | grip (s) |",
            "|---" * (len(LABELS) + 3) + "|",
        ]
        for c, s in entry["conditions"].items():
            cells = []
            for metric in METRICS:
                m, sd = s[metric]["mean"], s[metric]["sd"]
                cells.append(
                    "–"
                    if m is None
                    else (
                        f"{100 * s['success_rate']:.0f} %"
                        if metric == "success"
                        else f"{m:.2f} ± {sd:.2f}"
                    )
                )
            cells += [f"{s[p]['mean']:.1f}" if s[p]["mean"] is not None else "–" for p in PROXIES]
            lines.append(f"| {c} | " + " | ".join(cells) + " |")
        stats = entry.get("statistics")
        if stats:
            lines += [
                "",
                "| metric | Friedman χ² | p | Kendall's W | significant pairs (Wilcoxon, Bonferroni) |",
                "|---|---|---|---|---|",
            ]
            pair_lines = [
                "",
                "Pairwise (a − b over participants): Wilcoxon p with Bonferroni and Holm "
                "corrections, matched-pairs rank-biserial r (> 0: a larger), mean difference with "
                "its 95 % BCa bootstrap CI.",
                "",
                "| metric | pair | p (Bonferroni) | p (Holm) | r | mean a − b [95 % CI] |",
                "|---|---|---|---|---|---|",
            ]
            for metric, st in stats.items():
                if "note" in st:
                    lines.append(f"| {LABELS[metric]} | – | – | – | {st['note']} |")
                    continue
                pair_lines += [
                    f"| {LABELS[metric]} | {p['a']}–{p['b']} | {p['p_adjusted']:.3f} | "
                    f"{p['p_holm']:.3f} | {p['rank_biserial']:+.2f} | {p['mean_difference']:+.3g} "
                    f"[{p['ci_low']:+.3g}, {p['ci_high']:+.3g}] |"
                    for p in st["pairs"]
                    if "p_holm" in p  # summaries written before Holm was added lack them
                ]
                fr = st.get("friedman")
                pairs = (
                    ", ".join(
                        f"{p['a']}–{p['b']} (p={p['p_adjusted']:.3f})"
                        for p in st["pairs"]
                        if p["significant"]
                    )
                    or "none"
                )
                if fr:
                    lines.append(
                        f"| {LABELS[metric]} | {fr['statistic']:.2f} | {fr['p_value']:.4f} | {fr['kendall_w']:.2f} | {pairs} |"
                    )
                else:
                    lines.append(f"| {LABELS[metric]} | – | – | – | {pairs} |")
            lines += pair_lines
    return "\n".join(lines) + "\n"
