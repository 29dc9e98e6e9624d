"""The statistical tests of the experiments (scipy.stats), with Holm's correction.

``kruskal``      Kruskal-Wallis over k independent samples (the paper's test): do the samples come
                 from one distribution?
``pairwise``     two-sided Mann-Whitney U for every pair of samples, p-values Holm-adjusted within
                 the family, with the Vargha-Delaney effect size ``A = P(X > Y) + P(X = Y) / 2``
                 (0.5: no tendency; above 0.5: the first sample tends to be larger)
``paired``       the two-sided Wilcoxon signed-rank test of paired samples (zero differences
                 dropped, the default ``wilcox`` treatment)
``holm``         Holm's step-down adjustment of a family of p-values

A degenerate sample (all values equal, or all differences zero) has no evidence against the null
hypothesis: its p-value is 1, never an error.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from itertools import combinations

import numpy as np
from scipy import stats

#: the significance level of every verdict
ALPHA = 0.05
#: a sample of values
Sample = Sequence[float] | np.ndarray


class Verdict(StrEnum):
    """What a test says about a claim that A is better than B."""

    HOLDS = "holds"  # significant, in the claimed direction
    CONTRADICTED = "contradicted"  # significant, in the other direction
    NOT_SHOWN = "not shown"  # not significant at ALPHA


@dataclass(frozen=True)
class Comparison:
    """One two-sample test: ``first`` against ``second``."""

    first: str
    second: str
    statistic: float
    p: float  # raw
    p_adjusted: float  # Holm within its family (= p for a family of one)
    effect: float  # Vargha-Delaney A (Mann-Whitney) or the share of positive differences
    median_difference: float  # median(first) - median(second), or median of the differences

    def __post_init__(self) -> None:
        for name in ("p", "p_adjusted"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")
        if self.p_adjusted < self.p - 1e-12:
            raise ValueError("an adjusted p-value is never below the raw one")

    def verdict(self, larger_is_better: bool = True) -> Verdict:
        """Is ``first`` better than ``second`` (at :data:`ALPHA`, adjusted)?"""
        if self.p_adjusted >= ALPHA:
            return Verdict.NOT_SHOWN
        first_larger = self.effect > 0.5
        return Verdict.HOLDS if first_larger == larger_is_better else Verdict.CONTRADICTED


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input order.

    Sorted ascending ``p_(1) <= ... <= p_(m)``:
    ``adj_(i) = max over j <= i of min(1, (m - j + 1) p_(j))``.
    """
    m = len(p_values)
    order = np.argsort(np.asarray(p_values, dtype=float), kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, min(1.0, (m - rank) * float(p_values[index])))
        adjusted[index] = running
    return adjusted.tolist()


def _clean(sample: Sample) -> np.ndarray:
    values = np.asarray(sample, dtype=float)
    if not len(values) or not np.isfinite(values).all():
        raise ValueError("a sample must be non-empty and finite")
    return values


def kruskal(samples: Mapping[str, Sample]) -> tuple[float, float]:
    """Kruskal-Wallis H and its p-value over the samples (p = 1 if all values are equal)."""
    values = [_clean(s) for s in samples.values()]
    if len(values) < 2:
        raise ValueError("Kruskal-Wallis needs at least two samples")
    if len(np.unique(np.concatenate(values))) == 1:
        return 0.0, 1.0
    result = stats.kruskal(*values)
    return float(result.statistic), float(result.pvalue)


def vargha_delaney(first: np.ndarray, second: np.ndarray) -> float:
    """``P(X > Y) + P(X = Y) / 2`` over all pairs."""
    greater = (first[:, None] > second[None, :]).mean()
    equal = (first[:, None] == second[None, :]).mean()
    return float(greater + equal / 2)


def mann_whitney(first: Sample, second: Sample) -> tuple[float, float]:
    """Two-sided Mann-Whitney U of ``first`` and its p-value (p = 1 if all values are equal)."""
    a, b = _clean(first), _clean(second)
    if len(np.unique(np.concatenate([a, b]))) == 1:
        return float(len(a) * len(b) / 2), 1.0
    result = stats.mannwhitneyu(a, b, alternative="two-sided")
    return float(result.statistic), float(result.pvalue)


def pairwise(
    samples: Mapping[str, Sample], pairs: Sequence[tuple[str, str]] | None = None
) -> list[Comparison]:
    """Mann-Whitney U for ``pairs`` (default: every pair in order), Holm-adjusted together."""
    chosen = list(pairs) if pairs is not None else list(combinations(samples, 2))
    raw = []
    for first, second in chosen:
        statistic, p = mann_whitney(samples[first], samples[second])
        a, b = _clean(samples[first]), _clean(samples[second])
        raw.append((first, second, statistic, p, vargha_delaney(a, b), np.median(a) - np.median(b)))
    adjusted = holm([r[3] for r in raw])
    return [
        Comparison(first, second, statistic, p, p_adj, effect, float(diff))
        for (first, second, statistic, p, effect, diff), p_adj in zip(raw, adjusted, strict=True)
    ]


def paired(first: Sample, second: Sample, label: tuple[str, str]) -> Comparison:
    """Wilcoxon signed-rank of ``first - second`` (paired), as a family of one.

    ``effect``: the share of positive differences among the non-zero ones (0.5 if none).
    """
    a, b = _clean(first), _clean(second)
    if len(a) != len(b):
        raise ValueError("paired samples must have the same length")
    differences = a - b
    nonzero = differences[differences != 0]
    if not len(nonzero):
        return Comparison(*label, 0.0, 1.0, 1.0, 0.5, 0.0)
    result = stats.wilcoxon(a, b, zero_method="wilcox", alternative="two-sided")
    effect = float((nonzero > 0).mean())
    p = float(result.pvalue)
    return Comparison(*label, float(result.statistic), p, p, effect, float(np.median(differences)))


def adjust(comparisons: Sequence[Comparison]) -> list[Comparison]:
    """The same comparisons with their raw p-values Holm-adjusted as one family."""
    adjusted = holm([c.p for c in comparisons])
    return [
        Comparison(c.first, c.second, c.statistic, c.p, p_adj, c.effect, c.median_difference)
        for c, p_adj in zip(comparisons, adjusted, strict=True)
    ]
