"""The generated part of docs/experiments.md: every table, figure and verdict from the CSV files.

:func:`generated_block` is the Markdown between ``<!-- experiments:begin -->`` and
``<!-- experiments:end -->``; :func:`write_report` puts it into the doc and writes the figures;
:func:`check_doc` says where the doc differs from what the files give (empty: they agree).
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from matec.errors import MatecInputError
from matec.experiments import analysis as an
from matec.experiments.estimate import TaskRates, worker_seconds
from matec.experiments.protocol import PAPER_ARMS, PAPER_EFFORT_SECONDS, PROTOCOLS, Arm, Rule
from matec.experiments.statistics import ALPHA, Comparison, Verdict, adjust
from matec.experiments.tasks import protocol_tasks

BEGIN, END = "<!-- experiments:begin -->", "<!-- experiments:end -->"

# The paper's tables (its own HV scale: only the order within a row compares with ours).
PAPER_PRIORITY_HV = {
    (36, 5): (3.550, 3.556),
    (72, 5): (33.580, 33.640),
    (100, 5): (90.642, 90.778),
    (36, 8): (0.786, 0.790),
    (72, 8): (10.000, 10.040),
    (100, 8): (31.788, 31.892),
    (36, 10): (0.700, 0.702),
    (72, 10): (6.256, 6.276),
    (100, 10): (16.040, 16.122),
}
PAPER_ASSIGNMENT_HV = {  # in the order of PAPER_ARMS
    (36, 5): (0.102, 0.106, 0.118, 0.117),
    (72, 5): (1.991, 2.939, 4.479, 5.073),
    (100, 5): (5.128, 9.706, 9.740, 13.532),
    (36, 8): (0.195, 0.229, 0.331, 0.701),
    (72, 8): (1.057, 1.448, 1.683, 1.862),
    (100, 8): (3.380, 5.084, 5.940, 6.720),
    (36, 10): (0.430, 0.440, 0.550, 0.620),
    (72, 10): (8.704, 10.002, 12.484, 12.655),
    (100, 10): (2.212, 3.016, 3.902, 4.226),
}
_ = np.nan
PAPER_CSS = {  # C(row, column), rows and columns in the order of PAPER_ARMS
    (36, 5): (
        (_, 0.85, 0.44, 0.70),
        (0.92, _, 0.91, 0.83),
        (0.80, 0.85, _, 1.0),
        (0.80, 0.83, 0.86, _),
    ),
    (72, 5): ((_, 0.38, 0, 0), (1.0, _, 0, 0), (1.0, 1.0, _, 0.88), (1.0, 1.0, 1.0, _)),
    (100, 5): ((_, 0.01, 0, 0), (1.0, _, 0.18, 0), (1.0, 0.93, _, 0.30), (1.0, 1.0, 1.0, _)),
    (36, 8): ((_, 0.57, 0, 0), (1.0, _, 0, 0), (0.75, 0.53, _, 0), (1.0, 1.0, 1.0, _)),
    (72, 8): ((_, 0.63, 0, 0), (1.0, _, 0.07, 0.04), (1.0, 0.93, _, 0.91), (0.99, 1.0, 0.98, _)),
    (100, 8): ((_, 0.12, 0, 0), (1.0, _, 0.03, 0.02), (1.0, 0.93, _, 0.76), (1.0, 1.0, 0.98, _)),
    (36, 10): ((_, 0.52, 0, 0), (1.0, _, 0.01, 0), (1.0, 1.0, _, 0.75), (1.0, 1.0, 1.0, _)),
    (72, 10): ((_, 0.46, 0, 0), (1.0, _, 0, 0.04), (1.0, 1.0, _, 0.90), (1.0, 1.0, 0.98, _)),
    (100, 10): ((_, 0.22, 0, 0), (1.0, _, 0, 0), (1.0, 1.0, _, 0.89), (1.0, 1.0, 0.98, _)),
}


# --- formatting ----------------------------------------------------------------------------------


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown pipe table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def num(value: float, digits: int = 3) -> str:
    """Fixed decimals; '-' for NaN."""
    return "-" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def pval(p: float) -> str:
    """A p-value with two significant digits."""
    return "-" if not np.isfinite(p) else f"{p:.2g}"


def mean_sd(values: np.ndarray, digits: int = 3) -> str:
    """``mean ± sd`` (sd with ddof 1)."""
    if not len(values):
        return "-"
    sd = values.std(ddof=1) if len(values) > 1 else np.nan
    return f"{values.mean():.{digits}f} ± {num(sd, digits)}"


def set_cell(name: str) -> tuple[int, int]:
    """(T, V) of a set."""
    return an.set_label(name)


def verdict_word(comparison: Comparison, larger_is_better: bool = True) -> str:
    """The verdict of a comparison in the tables' words."""
    return str(comparison.verdict(larger_is_better))


# --- sections ------------------------------------------------------------------------------------


def protocols_section(results: an.Results) -> str:
    """The named protocols and their rough worker time, extrapolated from this run ("-" when
    it has no finished task of some kind to fit)."""
    rates = TaskRates.fit(results.runs, results.plans, results.tasks)
    rows = []
    for name, p in PROTOCOLS.items():
        hours = (
            "-" if rates.unfitted() else f"{worker_seconds(protocol_tasks(p), rates) / 3600:,.1f}"
        )
        rows.append(
            [
                f"`{name}`",
                len(p.sets),
                len(p.arms),
                f"{p.combinations} x {p.seeds}",
                ", ".join(map(str, p.checkpoints)),
                f"{p.runs:,}",
                f"{p.evaluations:,}",
                f"{p.plans:,}",
                hours,
                p.description,
            ]
        )
    header = [
        "protocol",
        "sets",
        "arms",
        "combinations x seeds",
        "checkpoints (evaluations)",
        "runs",
        "evaluations",
        "priority plans",
        "worker hours (estimate)",
        "what for",
    ]
    return (
        "Worker hours: this run's seconds per evaluation, per plan and per bound set, fitted "
        "linearly in the number of tasks, times each protocol's work (a rough estimate, "
        "`matec.experiments.estimate`: the hybrid's seeding is counted per evaluation; "
        "`run` prints it for the tasks left before it starts).\n\n" + table(header, rows)
    )


def protocol_section(results: an.Results) -> str:
    """What ran, how long it took, and the fraction of the paper's effort."""
    p = results.protocol
    tasks = results.tasks.assign(kind=results.tasks["kind"].astype(str))
    by_kind = tasks.groupby("kind")["seconds"].agg(["size", "sum"])
    paper_runs = results.runs[results.runs["arm"].isin([str(a) for a in PAPER_ARMS])]
    run_seconds = float(paper_runs["seconds"].sum())
    fraction = run_seconds / PAPER_EFFORT_SECONDS
    lines = [
        f"{p.description[0].upper()}{p.description[1:]}. {p.summary()[0].upper()}"
        f"{p.summary()[1:]}.",
        "",
        f"Finished tasks: {len(tasks)} "
        + "("
        + ", ".join(f"{int(r['size'])} {k}: {r['sum']:.0f} s" for k, r in by_kind.iterrows())
        + f"; {by_kind['sum'].sum():.0f} s of worker time in all).",
        "",
        f"**Fraction of the paper's effort.** The paper's four algorithms ran "
        f"{len(paper_runs)} times here for {run_seconds:.0f} s of worker time in all (mean "
        f"{paper_runs['seconds'].mean():.1f} s per run of {p.budget} evaluations); the paper ran "
        f"them 9 sets x 30 combinations x 4 algorithms x 20 min = "
        f"{PAPER_EFFORT_SECONDS / 3600:.0f} h: this run is **1/{1 / fraction:,.0f}** of it "
        f"({len(results.sets())} of 9 sets, {p.combinations * p.seeds} of 30 runs per set and "
        f"algorithm, {paper_runs['seconds'].mean() / 1200:.2%} of a run's 20 minutes).",
    ]
    return "\n".join(lines) + "\n"


def priority_section(results: an.Results) -> tuple[str, dict[str, dict[str, Comparison]]]:
    """The priority-rule table and its paired tests (Holm over the sets, per measure)."""
    both = an.priority_scenario_hv(results.plans)
    set_hv = an.priority_set_hv(both)
    sets = [s for s in results.protocol.priority_sets if s in set(both["set"])]
    raw = {name: an.priority_tests(both, name) for name in sets}
    tests: dict[str, dict[str, Comparison]] = {name: {} for name in sets}
    for column in ("scenario_HV", "G1", "G3", "wasted_energy"):
        adjusted = adjust([raw[name][column] for name in sets])
        for name, comparison in zip(sets, adjusted, strict=True):
            tests[name][column] = comparison
    rows = []
    for name in sets:
        t, v = set_cell(name)
        mine = both[both["set"] == name]
        hv = {
            rule: set_hv[(set_hv["set"] == name) & (set_hv["rule"] == str(rule))]["HV"].to_numpy()
            for rule in Rule
        }
        means = {
            (rule, col): mine[mine["rule"] == str(rule)][col].mean()
            for rule in Rule
            for col in ("G1", "wasted_energy")
        }
        paper = PAPER_PRIORITY_HV.get((t, v), (np.nan, np.nan))
        s = tests[name]
        rows.append(
            [
                t,
                v,
                mine["scenario"].size // 2,
                mean_sd(hv[Rule.BENCHMARK]),
                mean_sd(hv[Rule.PROPOSED]),
                f"{num(paper[0])} / {num(paper[1])}",
                f"{s['scenario_HV'].effect:.0%}",
                pval(s["scenario_HV"].p_adjusted),
                f"{means[(Rule.BENCHMARK, 'G1')]:.0f} / {means[(Rule.PROPOSED, 'G1')]:.0f}",
                pval(s["G1"].p_adjusted),
                f"{means[(Rule.BENCHMARK, 'wasted_energy')] / 1000:.1f} / "
                f"{means[(Rule.PROPOSED, 'wasted_energy')] / 1000:.1f}",
                pval(s["wasted_energy"].p_adjusted),
            ]
        )
    header = [
        "T",
        "V",
        "scenarios",
        "HV benchmark",
        "HV proposed",
        "paper HV bench / prop",
        "proposed's scenario HV higher",
        "p (scenario HV)",
        "mean G1 bench / prop (s)",
        "p (G1)",
        "mean wasted energy bench / prop (kJ)",
        "p (wasted)",
    ]
    text = (
        "HV benchmark / proposed: mean ± sd over the task combinations of the HV of each rule's "
        "point set (one normalisation per instance for both rules). *Scenario HV higher*: the "
        "share of the scenarios (among those where the two rules differ) in which the proposed "
        "rule's point has the larger HV. p: paired Wilcoxon signed-rank per scenario (two-sided), "
        "Holm-adjusted over the sets.\n\n" + table(header, rows)
    )
    return text, tests


def assignment_section(results: an.Results, final: pd.DataFrame) -> tuple[str, dict]:
    """The HV table (mean ± sd), Kruskal-Wallis and the paper's values."""
    sets, arms = results.sets(), results.arms()
    tests = {name: an.paper_arm_tests(final, name) for name in sets}
    rows = []
    for name in sets:
        t, v = set_cell(name)
        data = an.samples(final, name, arms)
        best = max(arms, key=lambda a: data[a].mean() if len(data[a]) else -np.inf)
        cells = [("**" + mean_sd(data[a]) + "**") if a == best else mean_sd(data[a]) for a in arms]
        (h, p), _ = tests[name]
        paper = PAPER_ASSIGNMENT_HV.get((t, v), (np.nan,) * 4)
        rows.append(
            [
                t,
                v,
                len(data[arms[0]]),
                *cells,
                f"H = {h:.1f}, p = {pval(p)}",
                " / ".join(num(x) for x in paper),
            ]
        )
    header = ["T", "V", "runs", *arms, "Kruskal-Wallis (paper's 4)", "paper (its scale, 4 arms)"]
    return table(header, rows), tests


def pairwise_section(tests: dict) -> str:
    """The six pairwise tests per set (Holm within the set)."""
    rows = []
    for name, (_, comparisons) in tests.items():
        t, v = set_cell(name)
        for c in comparisons:
            rows.append(
                [
                    f"{t}t-{v}a",
                    f"{c.first} vs {c.second}",
                    f"{c.effect:.2f}",
                    num(c.median_difference),
                    pval(c.p),
                    pval(c.p_adjusted),
                    "**differ**" if c.p_adjusted < ALPHA else "-",
                ]
            )
    header = [
        "set",
        "pair",
        "A (P first > second)",
        "median HV difference",
        "p",
        "p Holm",
        f"at {ALPHA}",
    ]
    return table(header, rows)


def curve_section(results: an.Results, curves: pd.DataFrame) -> str:
    """HV mean ± sd at every checkpoint, the mean seconds, and Kruskal-Wallis per checkpoint."""
    out = []
    arms = results.arms()
    paper = [str(a) for a in PAPER_ARMS]
    for name in results.sets():
        mine = curves[curves["set"] == name]
        header = ["arm", *[f"{c} evals" for c in results.protocol.checkpoints]]
        rows = []
        for arm in arms:
            cells = []
            for c in results.protocol.checkpoints:
                at = mine[(mine["arm"] == arm) & (mine["evaluations"] == c)]
                cells.append(f"{mean_sd(at['HV'].to_numpy())} ({at['seconds'].mean():.1f} s)")
            rows.append([arm, *cells])
        kw = []
        for c in results.protocol.checkpoints:
            at = mine[mine["evaluations"] == c]
            _, p = an.kruskal({a: at[at["arm"] == a]["HV"].to_numpy() for a in paper})
            order = sorted(paper, key=lambda a: -at[at["arm"] == a]["HV"].mean())
            kw.append(f"p = {pval(p)}; best: {order[0]}")
        rows.append(["Kruskal-Wallis (paper's 4)", *kw])
        out.append(
            f"**{name}** (HV mean ± sd over the runs; in brackets the mean wall time at "
            "that point)\n\n" + table(header, rows)
        )
    return "\n".join(out)


def ablation_section(
    results: an.Results, final: pd.DataFrame, best: pd.DataFrame
) -> tuple[str, dict]:
    """The ablations of ARC and of the guided operators, and the hybrid."""
    rows, found = [], {}
    for name in results.sets():
        t, v = set_cell(name)
        found[name] = an.ablation_tests(final, best, name, results.arms())
        for item in found[name]:
            hv, g2 = item.hv, item.g2
            rows.append(
                [
                    f"{t}t-{v}a",
                    item.what,
                    f"{hv.first} vs {hv.second}",
                    f"{item.hv_means[0]:.3f} / {item.hv_means[1]:.3f}",
                    pval(hv.p_adjusted),
                    f"{item.g2_means[0]:.0f} / {item.g2_means[1]:.0f}",
                    pval(g2.p_adjusted),
                ]
            )
    header = [
        "set",
        "ablation",
        "arms",
        "mean HV",
        "p Holm (HV)",
        "mean best G2 (s)",
        "p Holm (G2)",
    ]
    text = (
        "Mann-Whitney U (two-sided) of the final HV and of the best makespan G2 of each run's "
        "front, Holm-adjusted over the comparisons of the set.\n\n" + table(header, rows)
    )
    return text, found


def css_section(results: an.Results, css: pd.DataFrame) -> tuple[str, dict]:
    """Mean C(row, column) over the runs, ours / the paper's."""
    arms = [str(a) for a in PAPER_ARMS]
    rows, dominance = [], {}
    for name in results.sets():
        t, v = set_cell(name)
        mine = css[css["set"] == name]
        paper = PAPER_CSS.get((t, v))
        for i, row in enumerate(arms):
            cells = []
            for j, column in enumerate(arms):
                if row == column:
                    cells.append("-")
                    continue
                value = mine[(mine["row"] == row) & (mine["column"] == column)]["C"].mean()
                theirs = num(paper[i][j], 2) if paper else "-"
                cells.append(f"{num(value, 2)} / {theirs}")
            rows.append([v if i == 0 else "", t if i == 0 else "", row, *cells])
        dominance[name] = {
            (a, b): an.css_dominance_test(css, name, a, b)
            for a, b in (
                (str(Arm.NSGA2_IMPROVED), str(Arm.NSGA2_BENCHMARK)),
                (str(Arm.NSGA2_IMPROVED), str(Arm.ALNS_IMPROVED)),
                (str(Arm.NSGA2_IMPROVED), str(Arm.ALNS_BENCHMARK)),
                (str(Arm.ALNS_IMPROVED), str(Arm.ALNS_BENCHMARK)),
            )
        }
    header = ["AGVs", "Tasks", "C(row, column)", *arms]
    return table(header, rows), dominance


def gap_section(results: an.Results, best: pd.DataFrame) -> str:
    """Mean certified gap of each objective's best value per arm."""
    gaps = an.gap_table(results, best)
    if not len(gaps):
        return "No bounds in this run.\n"
    rows = []
    for name in results.sets():
        t, v = set_cell(name)
        mine = gaps[gaps["set"] == name]
        for arm in results.arms():
            at = mine[mine["arm"] == arm].set_index("objective")
            rows.append(
                [
                    f"{t}t-{v}a",
                    arm,
                    *[f"{at.loc[g, 'gap']:.1%} (max {at.loc[g, 'gap_max']:.1%})" for g in an.G],
                ]
            )
    proven = results.bounds.groupby("objective")["status"].apply(
        lambda s: int((s == "proven_optimum").sum())
    )
    combos = results.bounds.groupby(["set", "combination"]).ngroups
    note = ", ".join(f"{g} {proven.get(g, 0)} of {combos}" for g in an.G)
    header = ["set", "arm", *[f"gap {g}" for g in an.G]]
    return (
        "Mean over the runs (max in brackets) of `(best G_i of the final front - bound_i) / "
        "bound_i`, each run against its own combination's certified lower bounds (`matec "
        "bound`). The true gap to the optimum is at most this. Bounds that are a relaxation's "
        f"proven optimum (not a time-limited dual bound): {note}.\n\n" + table(header, rows)
    )


def _count(verdicts: list[Verdict], p_values: list[float], adjusted: bool = True) -> str:
    holds = sum(v is Verdict.HOLDS for v in verdicts)
    against = sum(v is Verdict.CONTRADICTED for v in verdicts)
    ps = ", ".join(pval(p) for p in p_values)
    kind = "p Holm" if adjusted else "p"
    return (
        f"**holds on {holds} of {len(verdicts)}** set(s), contradicted on {against} ({kind}: {ps})"
    )


def claims_section(
    priority: dict[str, dict[str, Comparison]],
    tests: dict,
    ablations: dict,
    dominance: dict,
    counts: dict[str, tuple[int, int]],
) -> str:
    """Each of the paper's claims, whether it holds and by which test.

    ``counts``: ``priority_set_hv`` (sets where the proposed rule's mean set HV is higher, sets)
    and ``nsga2_improved_best`` (sets where NSGA-II_improved has the best mean HV of the four).
    """

    def pair(name: str, first: Arm, second: Arm) -> Comparison:
        for c in tests[name][1]:
            if (c.first, c.second) == (str(first), str(second)):
                return c
            if (c.first, c.second) == (str(second), str(first)):
                return Comparison(
                    c.second,
                    c.first,
                    c.statistic,
                    c.p,
                    c.p_adjusted,
                    1 - c.effect,
                    -c.median_difference,
                )
        raise KeyError((first, second))

    def pairs(first: Arm, second: Arm) -> str:
        found = [pair(name, first, second) for name in tests]
        return _count([c.verdict() for c in found], [c.p_adjusted for c in found])

    pr = [priority[n]["scenario_HV"] for n in priority]
    wasted = [priority[n]["wasted_energy"] for n in priority]
    kw = [tests[n][0][1] for n in tests]
    claims = [
        "*The proposed priority rule has a higher HV than the benchmark on every set* (Table "
        '"priority rules"). Paired Wilcoxon per scenario of the scenario HV, per set: '
        + _count([c.verdict() for c in pr], [c.p_adjusted for c in pr])
        + ". The HV of the rules' whole point sets (the paper's measure) is higher for the "
        "proposed rule on {} of {} sets (mean over the combinations; too few combinations for "
        "a test).".format(*counts["priority_set_hv"]),
        "*The proposed rule saves energy at conflicts* (Section 4.2, managerial insights). "
        "Paired Wilcoxon per scenario of the wasted energy (lower is better), per set: "
        + _count(
            [c.verdict(larger_is_better=False) for c in wasted], [c.p_adjusted for c in wasted]
        )
        + ".",
        "*Kruskal-Wallis: the four algorithms' HVs come from different distributions.* "
        f"Kruskal-Wallis per set at the full budget: p < {ALPHA} on "
        f"{sum(p < ALPHA for p in kw)} of {len(kw)} set(s) (p: {', '.join(pval(p) for p in kw)}).",
        "*NSGA-II_improved has the best HV of the four* (the paper's table: on {} of {} sets). "
        "Here the best mean HV of the four on {} of {} set(s); whether the differences are "
        "significant: the next claims and the pairwise table.".format(
            *counts["paper_nsga2_improved_best"], *counts["nsga2_improved_best"]
        ),
        "*ALNS_improved outperforms ALNS_benchmark.* Mann-Whitney, Holm over the six pairs of "
        "the set: " + pairs(Arm.ALNS_IMPROVED, Arm.ALNS_BENCHMARK) + ".",
        "*NSGA-II_improved outperforms NSGA-II_benchmark.* Same test: "
        + pairs(Arm.NSGA2_IMPROVED, Arm.NSGA2_BENCHMARK)
        + ".",
        "*NSGA-II is better than ALNS, in both variants.* Same test; improved: "
        + pairs(Arm.NSGA2_IMPROVED, Arm.ALNS_IMPROVED)
        + "; benchmark: "
        + pairs(Arm.NSGA2_BENCHMARK, Arm.ALNS_BENCHMARK)
        + ".",
    ]
    arc = [i for n in ablations for i in ablations[n] if i.hv.second == str(Arm.NSGA2_NO_ARC)]
    if arc:
        claims.append(
            "*The reason is ARC, which keeps a better balance of tasks among the AGVs* (the "
            "paper's hypothesis). Ablation NSGA-II_improved vs NSGA-II_improved_noARC "
            "(Mann-Whitney, Holm over the ablations of the set), HV: "
            + _count([i.hv.verdict() for i in arc], [i.hv.p_adjusted for i in arc])
            + "; best makespan G2 (lower is better): "
            + _count(
                [i.g2.verdict(larger_is_better=False) for i in arc],
                [i.g2.p_adjusted for i in arc],
            )
            + "."
        )
    for a, b, words in (
        (Arm.NSGA2_IMPROVED, Arm.NSGA2_BENCHMARK, "NSGA-II_improved dominates NSGA-II_benchmark"),
        (Arm.NSGA2_IMPROVED, Arm.ALNS_IMPROVED, "NSGA-II_improved dominates ALNS_improved"),
        (Arm.ALNS_IMPROVED, Arm.ALNS_BENCHMARK, "ALNS_improved completely dominates the benchmark"),
    ):
        found = [dominance[n][(str(a), str(b))] for n in dominance]
        claims.append(
            f"*CSS: {words}.* Paired Wilcoxon over the runs of C({a}, {b}) - C({b}, {a}), per "
            "set (unadjusted): "
            + _count([c.verdict() for c in found], [c.p for c in found], adjusted=False)
            + "."
        )
    lines = [f"{number}. {claim}" for number, claim in enumerate(claims, start=1)]
    return "\n".join(lines) + "\n"


# --- the whole block -----------------------------------------------------------------------------


def claim_counts(results: an.Results, final: pd.DataFrame) -> dict[str, tuple[int, int]]:
    """The counts behind claims 1 and 3b (see :func:`claims_section`)."""
    set_hv = an.priority_set_hv(an.priority_scenario_hv(results.plans))
    means = set_hv.groupby(["set", "rule"])["HV"].mean().unstack("rule")
    higher = int((means[str(Rule.PROPOSED)] > means[str(Rule.BENCHMARK)]).sum())
    paper = [str(a) for a in PAPER_ARMS]
    best = 0
    for name in results.sets():
        data = an.samples(final, name, paper)
        best += max(paper, key=lambda a: data[a].mean()) == str(Arm.NSGA2_IMPROVED)
    improved = PAPER_ARMS.index(Arm.NSGA2_IMPROVED)
    paper_best = sum(max(v) == v[improved] for v in PAPER_ASSIGNMENT_HV.values())
    return {
        "paper_nsga2_improved_best": (paper_best, len(PAPER_ASSIGNMENT_HV)),
        "priority_set_hv": (higher, len(means)),
        "nsga2_improved_best": (best, len(results.sets())),
    }


def figure_names(results: an.Results) -> dict[str, str]:
    """File names of the figures by role."""
    names = {f"box:{s}": f"experiments-hv-{s}.png" for s in results.sets()}
    names["curves"] = "experiments-hv-curves.png"
    names["priority"] = "experiments-priority-rules.png"
    return names


def generated_block(results: an.Results, figures: str = "figures") -> str:
    """The Markdown of every table (and the figure links) from the result files."""
    curves = an.hv_curves(results)
    final = an.final_hv(curves, results.protocol.budget)
    best = an.best_values(results)
    css = an.css_runs(results, [str(a) for a in PAPER_ARMS])
    priority_text, priority = priority_section(results)
    hv_text, tests = assignment_section(results, final)
    ablation_text, ablations = ablation_section(results, final, best)
    css_text, dominance = css_section(results, css)
    names = figure_names(results)
    boxes = "\n".join(
        f"![HV box plots, {s}]({figures}/{names['box:' + s]})" for s in results.sets()
    )
    parts = [
        "### The protocols\n\n" + protocols_section(results),
        "### The run\n\n" + protocol_section(results),
        "### Claims of the paper, tested\n\n"
        + claims_section(priority, tests, ablations, dominance, claim_counts(results, final)),
        "### Priority rules\n\n"
        + priority_text
        + f"\n![Priority rules per scenario]({figures}/{names['priority']})\n",
        f"### Task assignment: HV at {results.protocol.budget} evaluations\n\n"
        "Mean ± sd over the runs (task combinations x seeds) of the final front's HV, one "
        "normalisation per instance over all runs, arms and budgets; **bold**: the best mean. "
        "Kruskal-Wallis over the paper's four algorithms.\n\n" + hv_text + "\n" + boxes + "\n",
        "### Pairwise tests (Mann-Whitney U, Holm over the six pairs of a set)\n\n"
        + pairwise_section(tests),
        "### HV against the budget\n\n"
        + curve_section(results, curves)
        + f"\n![HV against evaluations and seconds]({figures}/{names['curves']})\n",
        "### Ablations: ARC, the guided operators, the hybrid\n\n" + ablation_text,
        "### CSS (ours / the paper's)\n\n" + css_text,
        "### Certified gaps of the best values\n\n" + gap_section(results, best),
    ]
    return "\n".join(parts)


def write_figures(results: an.Results, folder: Path) -> list[Path]:
    """Every figure of the block into ``folder``."""
    from matec.experiments import figures as fig

    folder.mkdir(parents=True, exist_ok=True)
    names = figure_names(results)
    curves = an.hv_curves(results)
    final = an.final_hv(curves, results.protocol.budget)
    written = [
        fig.hv_boxplot(final, s, results.arms(), folder / names[f"box:{s}"]) for s in results.sets()
    ]
    written.append(
        fig.budget_curves(
            an.curve_summary(curves), results.sets(), results.arms(), folder / names["curves"]
        )
    )
    both = an.priority_scenario_hv(results.plans)
    sets = [s for s in results.protocol.priority_sets if s in set(both["set"])]
    written.append(fig.priority_differences(both, sets, folder / names["priority"]))
    return written


def _split(doc: str) -> tuple[str, str, str]:
    if BEGIN not in doc or END not in doc or doc.index(BEGIN) > doc.index(END):
        raise MatecInputError("--doc", f"has no {BEGIN} ... {END} markers")
    head, rest = doc.split(BEGIN, 1)
    body, tail = rest.split(END, 1)
    return head, body, tail


def write_report(results_folder: Path, doc: Path, figures: Path) -> list[Path]:
    """Write the figures and the doc's generated part; returns the files written."""
    results = an.Results.load(results_folder)
    block = generated_block(results, figure_link(doc, figures))
    head, _, tail = _split(doc.read_text(encoding="utf-8"))
    doc.write_text(f"{head}{BEGIN}\n{block}\n{END}{tail}", encoding="utf-8")
    return [doc, *write_figures(results, figures)]


def figure_link(doc: Path, figures: Path) -> str:
    """The figures' folder as the doc links it (relative to the doc)."""
    return Path(os.path.relpath(figures.resolve(), doc.resolve().parent)).as_posix()


def check_doc(results_folder: Path, doc: Path, figures: Path) -> str:
    """The differences between the doc's generated part and what the files give ('' if none)."""
    results = an.Results.load(results_folder)
    expected = f"\n{generated_block(results, figure_link(doc, figures))}\n"
    _, actual, _ = _split(doc.read_text(encoding="utf-8"))
    if actual == expected:
        return ""
    diff = difflib.unified_diff(
        actual.splitlines(), expected.splitlines(), "doc", "from the CSV files", lineterm="", n=1
    )
    return "\n".join(diff)
