"""NASA-TLX analysis of a real user study: ``bicast tlx RESPONSES.csv [--weights WEIGHTS.csv]``.

Synthetic operators never produce TLX scores: this reads questionnaires people filled in.

## Responses file (CSV, one row per participant × condition × task)

    participant,condition,task,mental,physical,temporal,performance,effort,frustration
    P01,manual,A,70,65,60,45,70,55
    P01,fixed,A,55,50,50,40,55,45

- ``participant`` and ``condition`` are required; ``task`` is optional (one rating per condition).
- The six subscales (Hart & Staveland): mental, physical and temporal demand, performance, effort,
  frustration, each from 0 to ``--scale`` (default 100; the paper used 0-10: ``--scale 10``).
  Headers are case-insensitive; "Mental Demand", "mental_demand" and "Frustration Level" work too.
- Performance is scored as on the official form: 0 = perfect, max = failure, so lower is better on
  every subscale. A form whose performance item runs the other way: ``--performance-reversed``.
- Other columns (dates, notes) are ignored; lines starting with ``#`` are comments.

## Weights (optional, ``--weights FILE``): the 15 pairwise comparisons

``participant`` plus any of ``condition`` / ``task`` (the weights then apply to the responses that
match), and either
- the tallies: one column per subscale, how often it was chosen (integers 0-5, summing to 15, and a
  set of tallies 15 real comparisons can give), or
- the choices: 15 columns named ``<a>_<b>`` (``mental_physical``, ..., ``effort_frustration``), each
  holding the subscale chosen in that pair.

## What it computes
Raw TLX = the unweighted mean of the six ratings (the paper's "Overall"); weighted TLX =
Σ tally_i × rating_i / 15 (when weights are given). The table is the paper's: mean ± SD per subscale
and condition over all responses (participant × task), lowest (best) mean in bold, per task and for
all tasks. Statistics per subscale and for the scores: Friedman across conditions (k ≥ 3) with
Kendall's W, Wilcoxon signed-rank pairs with Bonferroni correction (``bicast_sim.study.stats``), on
each participant's rating per condition (for all tasks: their mean over tasks); participants who
lack a condition are left out of that test, and the report says so. Radar charts per task.

Bad input gets one ``TlxError`` naming the file, row (line number) and column.
"""

from __future__ import annotations

import argparse
import csv
import difflib
import json
import math
import os
import re
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path

import numpy as np

from bicast_sim.study.stats import friedman, pairwise_wilcoxon

DIMENSIONS = ("mental", "physical", "temporal", "performance", "effort", "frustration")
LABELS = {
    "mental": "Mental",
    "physical": "Physical",
    "temporal": "Temporal",
    "performance": "Performance",
    "effort": "Effort",
    "frustration": "Frustration",
}
PAIRS = tuple(combinations(DIMENSIONS, 2))  # the 15 comparisons
N_COMPARISONS = len(PAIRS)
RADAR_LABELS = {
    "mental": "Mental",
    "physical": "Physical",
    "temporal": "Temporal",
    "performance": "Perform.",
    "effort": "Effort",
    "frustration": "Frustr.",
}
SCORES = ("raw_tlx", "weighted_tlx")
SCORE_LABELS = {"raw_tlx": "Overall (raw TLX)", "weighted_tlx": "Weighted TLX"}
ALL_TASKS = "all"
# Condition order and colours of the paper's figure (manual red, fixed blue, discrete orange, Bi-CAST teal).
KNOWN_CONDITIONS = ("manual", "fixed", "discrete", "bicast", "oracle")
CONDITION_COLOURS = {
    "manual": "#d62728",
    "fixed": "#1f77b4",
    "discrete": "#ff7f0e",
    "bicast": "#17a2a2",
    "oracle": "#7f7f7f",
}


class TlxError(ValueError):
    """A questionnaire or weights file that cannot be analysed (the message names row and column)."""


# ------------------------------------------------------------------------------------ reading
def _normalise_header(name: str) -> str:
    key = re.sub(r"[\s\-]+", "_", name.strip().lower())
    key = re.sub(r"_(demand|level)$", "", key)
    return {
        "frustration_level": "frustration",
        "participant_id": "participant",
        "subject": "participant",
        "id": "participant",
    }.get(key, key)


def _condition_key(name: str) -> str:
    return re.sub(r"[^a-z]", "", name.lower())


@dataclass(frozen=True)
class Response:
    line: int
    participant: str
    condition: str
    task: str
    ratings: np.ndarray  # (6,) in DIMENSIONS order, on the file's scale, lower = less workload


@dataclass
class TlxData:
    """Validated responses (and weights) of one study."""

    responses: list[Response]
    scale: float
    conditions: tuple[str, ...]
    tasks: tuple[str, ...]
    has_task: bool
    tallies: list[np.ndarray | None] = field(default_factory=list)  # per response, (6,) or None

    @property
    def weighted(self) -> bool:
        return bool(self.tallies) and all(t is not None for t in self.tallies)

    def ratings(self) -> np.ndarray:
        return np.stack([r.ratings for r in self.responses])

    def scores(self) -> dict[str, np.ndarray]:
        """Per response: raw TLX and, with weights, weighted TLX."""
        r = self.ratings()
        out = {"raw_tlx": raw_tlx(r)}
        if self.weighted:
            out["weighted_tlx"] = weighted_tlx(r, np.stack(self.tallies))
        return out


def _read_csv(path: Path, what: str) -> tuple[list[str], list[tuple[int, dict]]]:
    if not path.is_file():
        raise FileNotFoundError(f"{what} file not found: {path}")
    with path.open(newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f)
        header = None
        for cells in (
            reader
        ):  # comment lines (first cell starting with '#') and blank lines before the header
            if cells and cells[0].lstrip().startswith("#") or not any(c.strip() for c in cells):
                continue
            header = cells
            break
        if header is None:
            raise TlxError(f"{path}: the file is empty (expected a header row)")
        names = [_normalise_header(h) for h in header]
        seen = {}
        for i, n in enumerate(names):
            if n in seen and n:
                raise TlxError(f"{path}: columns {seen[n] + 1} and {i + 1} both are '{n}'")
            seen[n] = i
        rows = []
        for cells in reader:
            line = reader.line_num
            if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
                continue  # blank or comment line
            if len(cells) > len(names) and any(c.strip() for c in cells[len(names) :]):
                raise TlxError(
                    f"{path}: row {line} has {len(cells)} cells but the header has {len(names)} columns"
                )
            rows.append(
                (
                    line,
                    {
                        n: (cells[i].strip() if i < len(cells) else "")
                        for i, n in enumerate(names)
                        if n
                    },
                )
            )
    if not rows:
        raise TlxError(f"{path}: no data rows after the header")
    return names, rows


def _check_columns(
    path: Path, names: list[str], required: tuple[str, ...], known: tuple[str, ...]
) -> None:
    missing = [c for c in required if c not in names]
    for n in names:  # a near miss of a known column is a typo, not an extra column
        if n and n not in known:
            close = difflib.get_close_matches(n, known, n=1, cutoff=0.75)
            if close and close[0] not in names:
                raise TlxError(f"{path}: unknown column '{n}' (did you mean '{close[0]}'?)")
    if missing:
        raise TlxError(
            f"{path}: missing column(s) {', '.join(repr(m) for m in missing)} (header: {', '.join(n for n in names if n)})"
        )


def _where(path: Path, line: int, row: dict) -> str:
    ids = ", ".join(f"{k} {row[k]}" for k in ("participant", "condition", "task") if row.get(k))
    return f"{path}: row {line}" + (f" ({ids})" if ids else "")


def _number(path: Path, line: int, row: dict, column: str) -> float:
    text = row.get(column, "")
    if text == "":
        raise TlxError(f"{_where(path, line, row)}: column '{column}' is empty")
    try:
        value = float(text)
    except ValueError:
        raise TlxError(
            f"{_where(path, line, row)}: column '{column}' = {text!r} is not a number"
        ) from None
    if not math.isfinite(value):
        raise TlxError(
            f"{_where(path, line, row)}: column '{column}' = {text!r} is not a finite number"
        )
    return value


def _order_conditions(names: list[str]) -> tuple[str, ...]:
    unique = list(dict.fromkeys(names))
    rank = {c: i for i, c in enumerate(KNOWN_CONDITIONS)}
    known = sorted(
        (c for c in unique if _condition_key(c) in rank), key=lambda c: rank[_condition_key(c)]
    )
    return tuple(known + [c for c in unique if _condition_key(c) not in rank])


def read_responses(
    path: str | Path, scale: float = 100.0, performance_reversed: bool = False
) -> TlxData:
    """Read and validate a responses file (format in the module docstring)."""
    path = Path(path)
    if not (math.isfinite(scale) and scale > 0):
        raise TlxError(f"the scale maximum must be a finite number > 0, got {scale}")
    names, rows = _read_csv(path, "responses")
    _check_columns(
        path,
        names,
        ("participant", "condition", *DIMENSIONS),
        ("participant", "condition", "task", *DIMENSIONS),
    )
    has_task = "task" in names
    responses, first_line = [], {}
    for line, row in rows:
        for col in ("participant", "condition") + (("task",) if has_task else ()):
            if row.get(col, "") == "":
                raise TlxError(f"{_where(path, line, row)}: column '{col}' is empty")
        ratings = np.array([_number(path, line, row, d) for d in DIMENSIONS])
        for d, v in zip(DIMENSIONS, ratings, strict=True):
            if not 0.0 <= v <= scale:
                hint = (
                    " (a 0-100 questionnaire? use --scale 100)" if scale < 100 and v <= 100 else ""
                )
                raise TlxError(
                    f"{_where(path, line, row)}: column '{d}' = {row[d]} is outside 0-{scale:g}{hint}"
                )
        if performance_reversed:
            ratings[DIMENSIONS.index("performance")] = (
                scale - ratings[DIMENSIONS.index("performance")]
            )
        key = (row["participant"], row["condition"], row["task"] if has_task else ALL_TASKS)
        if key in first_line:
            what = f"participant {key[0]}, condition {key[1]}" + (
                f", task {key[2]}" if has_task else ""
            )
            raise TlxError(
                f"{path}: rows {first_line[key]} and {line} both rate {what} (duplicate row)"
            )
        first_line[key] = line
        responses.append(Response(line, *key, ratings=ratings))
    conditions = _order_conditions([r.condition for r in responses])
    tasks = tuple(dict.fromkeys(r.task for r in responses))
    return TlxData(
        responses, float(scale), conditions, tuple(sorted(tasks)) if has_task else tasks, has_task
    )


# ------------------------------------------------------------------------------------ weights
def tallies_from_choices(choices: dict[tuple[str, str], str]) -> np.ndarray:
    """Tallies (6,) from the winner of each of the 15 pairs."""
    tallies = np.zeros(len(DIMENSIONS), dtype=int)
    for pair in PAIRS:
        tallies[DIMENSIONS.index(choices[pair])] += 1
    return tallies


def check_tallies(tallies: np.ndarray) -> str | None:
    """Why ``tallies`` cannot come from the 15 pairwise comparisons, or None when they can.

    Besides integers in 0-5 summing to 15, the tallies must be the score sequence of a tournament
    (Landau's theorem): any k subscales together won at least the C(k, 2) comparisons among themselves.
    """
    t = np.asarray(tallies, dtype=float)
    if not np.all(t == np.round(t)):
        return f"tallies {t.tolist()} are not whole numbers"
    t = t.astype(int)
    if t.min() < 0 or t.max() > len(DIMENSIONS) - 1:
        return f"tallies {t.tolist()} must each be 0-{len(DIMENSIONS) - 1} (a subscale meets the other five once each)"
    if t.sum() != N_COMPARISONS:
        return f"tallies {t.tolist()} sum to {t.sum()}, not {N_COMPARISONS} (one per pairwise comparison)"
    order = np.argsort(t, kind="stable")
    for k in range(2, len(DIMENSIONS)):
        low = order[:k]
        if t[low].sum() < k * (k - 1) // 2:
            names = ", ".join(DIMENSIONS[i] for i in low)
            return f"tallies {t.tolist()} are impossible: {names} won {t[low].sum()} comparisons in all, fewer than the {k * (k - 1) // 2} among themselves"
    return None


def read_weights(path: str | Path, data: TlxData) -> TlxData:
    """Attach the weights file's tallies to each response of ``data`` (format in the module docstring)."""
    path = Path(path)
    names, rows = _read_csv(path, "weights")
    pair_columns = [f"{a}_{b}" for a, b in PAIRS]
    ids = ("participant", "condition", "task")
    has_tallies = all(d in names for d in DIMENSIONS)
    has_pairs = any(c in names for c in pair_columns) or any(f"{b}_{a}" in names for a, b in PAIRS)
    if has_tallies == has_pairs:
        raise TlxError(
            f"{path}: give either the six tally columns ({', '.join(DIMENSIONS)}) or the 15 pair columns "
            f"({pair_columns[0]}, ..., {pair_columns[-1]}), not {'both' if has_tallies else 'neither'}"
        )
    if has_pairs:
        _check_columns(path, names, ("participant", *pair_columns), (*ids, *pair_columns))
    else:
        _check_columns(path, names, ("participant", *DIMENSIONS), (*ids, *DIMENSIONS))
    keys = tuple(k for k in ids if k in names)
    if "task" in keys and not data.has_task:
        raise TlxError(f"{path}: has a 'task' column but the responses have none")
    table: dict[tuple, tuple[int, np.ndarray]] = {}
    for line, row in rows:
        for col in keys:
            if row.get(col, "") == "":
                raise TlxError(f"{_where(path, line, row)}: column '{col}' is empty")
        if has_pairs:
            choices = {}
            for (a, b), col in zip(PAIRS, pair_columns, strict=True):
                value = _normalise_header(row.get(col, ""))
                if value == "":
                    raise TlxError(f"{_where(path, line, row)}: column '{col}' is empty")
                if value not in (a, b):
                    raise TlxError(
                        f"{_where(path, line, row)}: column '{col}' = {row[col]!r} must be '{a}' or '{b}'"
                    )
                choices[(a, b)] = value
            tallies = tallies_from_choices(choices)
        else:
            tallies = np.array([_number(path, line, row, d) for d in DIMENSIONS])
            problem = check_tallies(tallies)
            if problem:
                raise TlxError(f"{_where(path, line, row)}: {problem}")
            tallies = tallies.astype(int)
        key = tuple(row[k] for k in keys)
        if key in table:
            raise TlxError(
                f"{path}: rows {table[key][0]} and {line} both give weights for {', '.join(f'{k} {v}' for k, v in zip(keys, key, strict=True))} (duplicate row)"
            )
        table[key] = (line, tallies)
    out = []
    for r in data.responses:
        key = tuple(
            {"participant": r.participant, "condition": r.condition, "task": r.task}[k]
            for k in keys
        )
        if key not in table:
            raise TlxError(
                f"{path}: no weights for {', '.join(f'{k} {v}' for k, v in zip(keys, key, strict=True))} (rated in row {r.line} of the responses)"
            )
        out.append(table[key][1])
    data.tallies = out
    return data


# ------------------------------------------------------------------------------------ scores
def raw_tlx(ratings) -> np.ndarray:
    """Raw (unweighted) TLX: the mean of the six ratings, per row of ``ratings`` (N, 6)."""
    r = np.asarray(ratings, dtype=float)
    if r.shape[-1] != len(DIMENSIONS):
        raise ValueError(f"ratings need {len(DIMENSIONS)} columns, got shape {r.shape}")
    return r.mean(axis=-1)


def weighted_tlx(ratings, tallies) -> np.ndarray:
    """Weighted TLX: Σ tally_i · rating_i / 15 per row (ratings and tallies (N, 6))."""
    r, t = np.asarray(ratings, dtype=float), np.asarray(tallies, dtype=float)
    if r.shape != t.shape or r.shape[-1] != len(DIMENSIONS):
        raise ValueError(
            f"ratings {r.shape} and tallies {t.shape} must both be (N, {len(DIMENSIONS)})"
        )
    return (r * t).sum(axis=-1) / N_COMPARISONS


# ------------------------------------------------------------------------------------ analysis
def _measures(data: TlxData) -> dict[str, np.ndarray]:
    ratings = data.ratings()
    out = {d: ratings[:, i] for i, d in enumerate(DIMENSIONS)}
    out.update(data.scores())
    return out


def _statistics(data: TlxData, values: np.ndarray, task: str) -> dict:
    """Friedman + Wilcoxon/Bonferroni over participants with every condition (for ``task``, or their
    mean over tasks for ALL_TASKS)."""
    per: dict[str, dict[str, list[float]]] = {}
    for r, v in zip(data.responses, values, strict=True):
        if task == ALL_TASKS or r.task == task:
            per.setdefault(r.participant, {}).setdefault(r.condition, []).append(float(v))
    complete = [p for p, by in per.items() if all(c in by for c in data.conditions)]
    if (
        task == ALL_TASKS and data.has_task
    ):  # a participant's mean over tasks needs the same tasks everywhere
        complete = [p for p in complete if len({len(per[p][c]) for c in data.conditions}) == 1]
    excluded = sorted(set(per) - set(complete))
    entry: dict = {"n": len(complete), "excluded_participants": excluded}
    k = len(data.conditions)
    if len(complete) < 2 or k < 2:
        entry["note"] = (
            f"not computed: needs ≥ 2 participants with every condition and ≥ 2 conditions (have {len(complete)}, {k})"
        )
        return entry
    table = np.array([[np.mean(per[p][c]) for c in data.conditions] for p in complete])
    if k >= 3:
        fr = friedman(table)
        entry["friedman"] = {
            "statistic": fr.statistic,
            "p_value": fr.p_value,
            "kendall_w": fr.kendall_w,
        }
    entry["pairs"] = [
        {
            "a": pr.a,
            "b": pr.b,
            "statistic": pr.statistic,
            "p_value": pr.p_value,
            "p_adjusted": pr.p_adjusted,
            "significant": pr.significant,
        }
        for pr in pairwise_wilcoxon(table, list(data.conditions))
    ]
    return entry


def analyse(data: TlxData) -> dict:
    """Means, SDs and statistics per measure (six subscales, raw and weighted TLX), per task and for all tasks."""
    measures = _measures(data)
    scopes = ([ALL_TASKS] if data.has_task and len(data.tasks) > 1 else []) + list(data.tasks)
    summary = {
        "scale_max": data.scale,
        "conditions": list(data.conditions),
        "tasks": list(data.tasks),
        "weighted": data.weighted,
        "participants": sorted({r.participant for r in data.responses}),
        "responses": len(data.responses),
        "scopes": {},
    }
    for scope in scopes:
        entry = {"measures": {}}
        for name, values in measures.items():
            m = {"conditions": {}}
            for c in data.conditions:
                v = np.array(
                    [
                        x
                        for r, x in zip(data.responses, values, strict=True)
                        if r.condition == c and (scope == ALL_TASKS or r.task == scope)
                    ]
                )
                m["conditions"][c] = {
                    "mean": float(v.mean()) if v.size else None,
                    "sd": float(v.std(ddof=1)) if v.size > 1 else None,
                    "n": int(v.size),
                }
            m["statistics"] = _statistics(data, values, scope)
            entry["measures"][name] = m
        summary["scopes"][scope] = entry
    return summary


def _best(means: dict[str, float | None]) -> set[str]:
    finite = {c: m for c, m in means.items() if m is not None}
    if not finite:
        return set()
    low = min(finite.values())
    return {c for c, m in finite.items() if math.isclose(m, low, rel_tol=0, abs_tol=1e-9)}


def _cell(stat: dict, digits: int) -> str:
    if stat["mean"] is None:
        return "–"
    return f"{stat['mean']:.{digits}f}" + (
        f" ± {stat['sd']:.{digits}f}" if stat["sd"] is not None else ""
    )


def table_markdown(summary: dict, scope: str, digits: int | None = None) -> str:
    """The paper's table for one scope: mean ± SD per measure and condition, the lowest in bold."""
    digits = digits if digits is not None else (2 if summary["scale_max"] <= 10 else 1)
    conditions = summary["conditions"]
    lines = ["| measure | " + " | ".join(conditions) + " |", "|---" * (len(conditions) + 1) + "|"]
    for name, m in summary["scopes"][scope]["measures"].items():
        best = _best({c: s["mean"] for c, s in m["conditions"].items()})
        cells = [
            (f"**{_cell(s, digits)}**" if c in best else _cell(s, digits))
            for c, s in m["conditions"].items()
        ]
        lines.append(f"| {LABELS.get(name) or SCORE_LABELS[name]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_latex(summary: dict, scope: str, digits: int | None = None) -> str:
    """The same table as a LaTeX tabular (booktabs), best in \\mathbf."""
    digits = digits if digits is not None else (2 if summary["scale_max"] <= 10 else 1)
    conditions = summary["conditions"]
    out = [
        r"\begin{tabular}{l" + "c" * len(conditions) + "}",
        r"\toprule",
        "Metric & " + " & ".join(conditions) + r" \\",
        r"\midrule",
    ]
    for name, m in summary["scopes"][scope]["measures"].items():
        if name == "raw_tlx":
            out.append(r"\midrule")
        best = _best({c: s["mean"] for c, s in m["conditions"].items()})
        cells = []
        for c, s in m["conditions"].items():
            text = (
                "–"
                if s["mean"] is None
                else f"{s['mean']:.{digits}f}"
                + (rf" \pm {s['sd']:.{digits}f}" if s["sd"] is not None else "")
            )
            cells.append(f"$\\mathbf{{{text}}}$" if c in best else f"${text}$")
        out.append(f"{LABELS.get(name) or SCORE_LABELS[name]} & " + " & ".join(cells) + r" \\")
    out += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(out) + "\n"


def statistics_markdown(summary: dict, scope: str) -> str:
    lines = [
        "| measure | n | Friedman χ² | p | Kendall's W | significant pairs (Wilcoxon, Bonferroni) |",
        "|---|---|---|---|---|---|",
    ]
    for name, m in summary["scopes"][scope]["measures"].items():
        st, label = m["statistics"], LABELS.get(name) or SCORE_LABELS[name]
        if "note" in st:
            lines.append(f"| {label} | {st['n']} | – | – | – | {st['note']} |")
            continue
        fr = st.get("friedman")
        pairs = (
            ", ".join(
                f"{p['a']}–{p['b']} (p={p['p_adjusted']:.3f})"
                for p in st["pairs"]
                if p["significant"]
            )
            or "none"
        )
        f_cells = (
            f"{fr['statistic']:.2f} | {fr['p_value']:.4f} | {fr['kendall_w']:.2f}"
            if fr
            else "– | – | –"
        )
        lines.append(f"| {label} | {st['n']} | {f_cells} | {pairs} |")
    excluded = sorted(
        {
            p
            for m in summary["scopes"][scope]["measures"].values()
            for p in m["statistics"].get("excluded_participants", [])
        }
    )
    if excluded:
        lines.append("")
        lines.append(f"Left out of the tests (a condition missing): {', '.join(excluded)}.")
    return "\n".join(lines)


def report_markdown(summary: dict, source: str) -> str:
    scale = summary["scale_max"]
    lines = [
        "# NASA-TLX workload",
        "",
        f"From `{source}`: {len(summary['participants'])} participants, {summary['responses']} responses, conditions "
        f"{', '.join(summary['conditions'])}; subscales 0-{scale:g}, lower is less workload (performance: 0 = perfect). "
        "Mean ± SD over the responses (participant × task); best (lowest) in bold. Overall = raw TLX (unweighted mean of the six)"
        + ("; weighted TLX from the 15 pairwise comparisons." if summary["weighted"] else "."),
    ]
    for scope in summary["scopes"]:
        title = (
            "All tasks"
            if scope == ALL_TASKS
            else (f"Task {scope}" if scope != ALL_TASKS else scope)
        )
        lines += [
            "",
            f"## {title}",
            "",
            table_markdown(summary, scope),
            "",
            "Statistics (per participant"
            + (", mean over tasks" if scope == ALL_TASKS else "")
            + "):",
            "",
            statistics_markdown(summary, scope),
        ]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------ radar charts
def condition_colour(condition: str, index: int) -> str:
    from matplotlib import colormaps

    key = _condition_key(condition)
    if key in CONDITION_COLOURS:
        return CONDITION_COLOURS[key]
    return colormaps["tab10"]((index + 4) % 10)


def radar_figure(summary: dict, out_stem: str | Path, width_in: float = 3.5) -> list[Path]:
    """Radar charts of the six subscale means per condition, one per task (per task scopes only;
    the pooled scope when there is no task), at ``width_in`` inches wide; writes PNG and PDF."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bicast_sim.study.figures import paper_style, save_figure

    scopes = [s for s in summary["scopes"] if s != ALL_TASKS] or list(summary["scopes"])
    cols = 1 if len(scopes) == 1 else 2
    rows = math.ceil((len(scopes) + (1 if cols == 2 and len(scopes) % 2 else 0)) / cols)
    angles = np.linspace(0, 2 * np.pi, len(DIMENSIONS), endpoint=False)
    closed = np.concatenate([angles, angles[:1]])
    scale = summary["scale_max"]
    with paper_style():
        fig = plt.figure(
            figsize=(width_in, 0.5 + rows * width_in / cols * 0.92), layout="constrained"
        )
        handles = []
        for i, scope in enumerate(scopes):
            ax = fig.add_subplot(rows, cols, i + 1, projection="polar")
            measures = summary["scopes"][scope]["measures"]
            for ci, c in enumerate(summary["conditions"]):
                means = [measures[d]["conditions"][c]["mean"] for d in DIMENSIONS]
                if any(m is None for m in means):
                    continue
                values = np.concatenate([means, means[:1]])
                colour = condition_colour(c, ci)
                (line,) = ax.plot(closed, values, color=colour, linewidth=1.0, label=c)
                ax.fill(closed, values, color=colour, alpha=0.12)
                if i == 0:
                    handles.append(line)
            ax.set_theta_offset(
                np.pi / 2
            )  # mental at the top, performance at the bottom: labels clear of each other
            ax.set_theta_direction(-1)
            ax.set_xticks(angles, [RADAR_LABELS[d] for d in DIMENSIONS])
            ax.set_ylim(0, scale)
            ticks = np.linspace(0, scale, 5)[1:]
            ax.set_yticks(ticks, [f"{v:g}" for v in ticks], fontsize=5, color="#555555")
            ax.set_rlabel_position(30)  # between the first two axes
            ax.tick_params(axis="x", pad=-1)
            ax.grid(linewidth=0.4)
            ax.set_title("all tasks" if scope == ALL_TASKS else f"task {scope}", pad=11)
        labels = [h.get_label() for h in handles]
        if cols == 2 and len(scopes) % 2:  # the empty cell holds the legend
            spare = fig.add_subplot(rows, cols, len(scopes) + 1)
            spare.axis("off")
            spare.legend(
                handles,
                labels,
                loc="center",
                frameon=False,
                title=f"0-{scale:g}, lower = less workload",
                title_fontsize=6,
            )
        else:
            fig.legend(
                handles,
                labels,
                loc="outside lower center",
                ncol=min(4, len(handles)),
                frameon=False,
            )
        paths = save_figure(fig, out_stem)
        plt.close(fig)
    return paths


# ------------------------------------------------------------------------------------ command
def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text(text)
    os.replace(tmp, path)


def run(
    responses: str | Path,
    out: str | Path,
    weights: str | Path | None = None,
    scale: float = 100.0,
    performance_reversed: bool = False,
) -> dict:
    """Read, validate, analyse; write report.md, summary.json, table.tex and the radar charts into ``out``."""
    data = read_responses(responses, scale=scale, performance_reversed=performance_reversed)
    if weights is not None:
        read_weights(weights, data)
    summary = analyse(data)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _write_atomic(out / "tlx_report.md", report_markdown(summary, str(responses)))
    _write_atomic(out / "tlx_summary.json", json.dumps(summary, indent=2))
    main_scope = next(iter(summary["scopes"]))
    _write_atomic(out / "tlx_table.tex", table_latex(summary, main_scope))
    summary["figures"] = [str(p) for p in radar_figure(summary, out / "tlx_radar")]
    return summary


def cmd_tlx(args: argparse.Namespace) -> int:
    out = args.out or str(Path(args.responses).with_suffix("")) + "_tlx"
    summary = run(args.responses, out, args.weights, args.scale, args.performance_reversed)
    scope = next(iter(summary["scopes"]))
    print(
        f"NASA-TLX, {'all tasks' if scope == ALL_TASKS else 'task ' + scope}: mean ± SD (best in bold)\n"
    )
    print(table_markdown(summary, scope))
    print()
    print(statistics_markdown(summary, scope))
    print(
        f"\nwrote {out}/tlx_report.md (per task too), tlx_summary.json, tlx_table.tex, "
        + ", ".join(Path(p).name for p in summary["figures"])
    )
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser(
        "tlx",
        help="analyse a NASA-TLX questionnaire file (real user studies)",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument(
        "responses",
        help="CSV: participant, condition, [task], mental, physical, temporal, performance, effort, frustration",
    )
    p.add_argument(
        "--weights",
        help="CSV of the 15 pairwise comparisons (tallies or choices) per participant [and condition/task]",
    )
    p.add_argument(
        "--scale",
        type=float,
        default=100.0,
        help="maximum of each subscale (default 100; the paper's 0-10: 10)",
    )
    p.add_argument(
        "--performance-reversed",
        action="store_true",
        help="the form's performance item runs failure (0) to perfect (max)",
    )
    p.add_argument("--out", help="output folder (default: RESPONSES without .csv + '_tlx')")
    p.set_defaults(func=cmd_tlx)
