"""The paper's statistics: a Friedman test across conditions, then pairwise Wilcoxon signed-rank
post-hoc tests with Bonferroni correction (via ``scipy.stats``).

Data are a repeated-measures table ``(n_subjects, k_conditions)``: one value of one metric per
participant (row) and condition (column), e.g. each participant's mean completion time per
condition. Effect size of the Friedman test is Kendall's coefficient of concordance,
W = χ²_F / (n (k − 1)) ∈ [0, 1] (0: no agreement between subjects on the ordering of the
conditions, 1: every subject ranks them the same). With ties scipy's χ²_F is tie-corrected, and so
is W.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy import stats

ALPHA = 0.05
CORRECTIONS = ("bonferroni", "none")
ZERO_METHODS = ("wilcox", "pratt", "zsplit")


@dataclass(frozen=True)
class FriedmanResult:
    """Friedman χ²_F ``statistic``, its asymptotic ``p_value``, Kendall's W, n subjects, k conditions."""

    statistic: float
    p_value: float
    kendall_w: float
    n: int
    k: int


@dataclass(frozen=True)
class PairResult:
    """One Wilcoxon signed-rank comparison of conditions ``a`` and ``b``.

    ``statistic`` is scipy's two-sided one, min(R⁺, R⁻); ``p_adjusted`` the corrected p-value and
    ``significant`` whether it is below alpha.
    """

    a: str
    b: str
    statistic: float
    p_value: float
    p_adjusted: float
    significant: bool


def _table(data, min_k: int = 2) -> np.ndarray:
    x = np.asarray(data, dtype=float)
    if x.ndim != 2:
        raise ValueError(
            f"data must be a 2-D table (n_subjects, k_conditions), got shape {x.shape}"
        )
    n, k = x.shape
    if n < 2:
        raise ValueError(f"need at least 2 subjects (rows), got {n}")
    if k < min_k:
        raise ValueError(f"need at least {min_k} conditions (columns), got {k}")
    if not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))[:5].tolist()
        raise ValueError(f"data has non-finite values (NaN/inf) at (subject, condition) {bad}")
    return x


def friedman(data) -> FriedmanResult:
    """Friedman test over the columns of ``data`` (n_subjects ≥ 2, k_conditions ≥ 3).

    Uses ``scipy.stats.friedmanchisquare`` (χ² approximation, tie-corrected), which needs k ≥ 3;
    for two conditions use ``pairwise_wilcoxon``. When every subject scores all conditions the same
    there is nothing to rank: statistic 0, p 1, W 0.
    """
    x = _table(data, min_k=2)
    n, k = x.shape
    if k < 3:
        raise ValueError(
            f"the Friedman test needs at least 3 conditions (columns), got {k}; "
            "compare two conditions with pairwise_wilcoxon"
        )
    if np.all(x == x[:, :1]):
        return FriedmanResult(statistic=0.0, p_value=1.0, kendall_w=0.0, n=n, k=k)
    res = stats.friedmanchisquare(*x.T)
    chi2 = float(res.statistic)
    return FriedmanResult(
        statistic=chi2, p_value=float(res.pvalue), kendall_w=chi2 / (n * (k - 1)), n=n, k=k
    )


def bonferroni(p_values, n_comparisons: int | None = None) -> np.ndarray:
    """Bonferroni-adjusted p-values: min(1, p × m), m the number of comparisons (default: all given)."""
    p = np.asarray(p_values, dtype=float)
    m = p.size if n_comparisons is None else int(n_comparisons)
    if m < 1:
        raise ValueError(f"the number of comparisons must be ≥ 1, got {m}")
    return np.minimum(1.0, p * m)


def pairwise_wilcoxon(
    data,
    labels,
    correction: str = "bonferroni",
    zero_method: str = "wilcox",
    alpha: float = ALPHA,
) -> list[PairResult]:
    """Two-sided Wilcoxon signed-rank tests of every pair of conditions (columns), in label order.

    ``labels`` names the k columns. Zero differences (a subject scoring both conditions the same)
    follow ``zero_method``: by default "wilcox", which drops them, as R's ``wilcox.test`` and SPSS
    do ("pratt" ranks then drops them, "zsplit" splits their ranks between signs). A pair whose
    differences are all zero gets statistic 0, p 1. Ties among the non-zero differences are handled
    by scipy's ``method="auto"``: the exact distribution without ties or zeros (n ≤ 50), an exact
    permutation distribution with them for n ≤ 13, the tie-corrected normal approximation beyond.
    ``correction`` is "bonferroni" (p × number of pairs, capped at 1) or "none".
    """
    x = _table(data, min_k=2)
    labels = [str(s) for s in labels]
    if len(labels) != x.shape[1]:
        raise ValueError(f"got {len(labels)} labels for {x.shape[1]} conditions (columns)")
    if len(set(labels)) != len(labels):
        raise ValueError(f"labels must be distinct, got {labels}")
    if correction not in CORRECTIONS:
        raise ValueError(f"correction must be one of {CORRECTIONS}, got {correction!r}")
    if zero_method not in ZERO_METHODS:
        raise ValueError(f"zero_method must be one of {ZERO_METHODS}, got {zero_method!r}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")

    pairs = list(combinations(range(x.shape[1]), 2))
    raw = []
    for i, j in pairs:
        if np.all(x[:, i] == x[:, j]):
            raw.append((0.0, 1.0))
            continue
        res = stats.wilcoxon(x[:, i], x[:, j], zero_method=zero_method, alternative="two-sided")
        raw.append((float(res.statistic), float(res.pvalue)))
    p = np.array([pv for _, pv in raw])
    p_adj = bonferroni(p) if correction == "bonferroni" else p
    return [
        PairResult(
            a=labels[i],
            b=labels[j],
            statistic=stat,
            p_value=float(pv),
            p_adjusted=float(pa),
            significant=bool(pa < alpha),
        )
        for (i, j), (stat, pv), pa in zip(pairs, raw, p_adj, strict=True)
    ]
