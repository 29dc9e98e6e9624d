"""Every number of the experiments' tables, computed from a result folder's CSV files only.

Hypervolume (HV)
    one normalisation per *instance* (set x task combination): ideal and nadir of every point that
    was in the archive of any run on that instance (all arms, seeds and checkpoints), reference 1.1
    per objective (:mod:`matec.metrics`). So the HV of every run at every budget on one instance is
    on one scale, and HV values of different combinations of a set are comparable in size (each
    lies in ``[0, 1.1^4]``). Mean +- sd are over the runs of a set (combinations x seeds).
Priority rules
    per instance, the points of both rules' scenarios (planned by both) share one normalisation;
    the HV of a rule is that of its point set, and the *scenario HV* of one plan is the HV of its
    single point (the paired Wilcoxon test compares the two rules scenario by scenario).
CSS
    ``C(row, column)`` of the final fronts of two arms on the same instance and seed index, mean
    over the runs of the set (the paper's equation, :func:`matec.metrics.coverage`).
Certified gaps
    per run and objective ``(best G_i of the final front - bound_i) / bound_i`` with the
    combination's certified lower bound (``matec bound``); mean over the runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from matec.bounds.gap import relative_width
from matec.errors import MatecInputError
from matec.experiments.protocol import PAPER_ARMS, Arm, ExperimentSet, Protocol, Rule
from matec.experiments.recording import front_at
from matec.experiments.runner import (
    PROTOCOL_FILE,
    TASKS_FILE,
    check_finished,
    read_marker,
    read_table,
)
from matec.experiments.statistics import Comparison, kruskal, paired, pairwise
from matec.metrics import REFERENCE_LEVEL, coverage, hypervolume, ideal_nadir
from matec.objectives import OBJECTIVE_NAMES

G = list(OBJECTIVE_NAMES)
INSTANCE = ["set", "combination"]


@dataclass(frozen=True)
class Results:
    """The CSV files of one protocol run (finished tasks only)."""

    protocol: Protocol
    runs: pd.DataFrame
    fronts: pd.DataFrame
    checkpoints: pd.DataFrame
    plans: pd.DataFrame
    bounds: pd.DataFrame
    tasks: pd.DataFrame

    @classmethod
    def load(cls, folder: Path) -> Results:
        """Read a result folder written by :func:`matec.experiments.runner.execute`."""
        protocol = Protocol.from_dict(read_marker(folder / PROTOCOL_FILE, "--results"))
        check_finished(folder, protocol)
        tables = {t: read_table(folder, t) for t in ("runs", "fronts", "checkpoints", "plans")}
        check_finite(folder / "fronts.csv", tables["fronts"], G)
        plans = tables["plans"]
        if len(plans):
            check_finite(folder / "plans.csv", plans[plans["ok"].astype(str) == "True"], G)
        return cls(
            protocol=protocol,
            bounds=read_table(folder, "bounds"),
            tasks=pd.read_csv(folder / TASKS_FILE),
            **tables,
        )

    def sets(self) -> list[str]:
        """Task-assignment sets with at least one finished run, in protocol order."""
        present = set(self.runs["set"]) if len(self.runs) else set()
        return [s for s in self.protocol.sets if s in present]

    def arms(self) -> list[str]:
        """Arms with runs, in protocol order."""
        present = set(self.runs["arm"]) if len(self.runs) else set()
        return [str(a) for a in self.protocol.arms if str(a) in present]


def check_finite(path: Path, table: pd.DataFrame, columns: list[str]) -> None:
    """Refuse a result table whose ``columns`` hold anything but finite numbers: one line naming
    the file, the task of the first such row and its column (a NaN made the hypervolume loop
    for ever)."""
    if not len(table):
        return
    values = table[columns].apply(pd.to_numeric, errors="coerce").to_numpy(float)
    bad = ~np.isfinite(values)
    if bad.any():
        row, column = (int(i) for i in np.argwhere(bad)[0])
        raise MatecInputError(
            "--results",
            f"{path}: {columns[column]} of a point of task {table['task'].iloc[row]} is "
            f"{table[columns[column]].iloc[row]!r}, not a finite number (the file was changed "
            "after the run)",
        )


def set_label(name: str) -> tuple[int, int]:
    """(T, V) of a set name."""
    parsed = ExperimentSet.parse(name)
    return parsed.tasks, parsed.agvs


# --- task assignment: HV per run and checkpoint -------------------------------------------------


def normalisations(fronts: pd.DataFrame) -> dict[tuple[str, int], tuple[np.ndarray, np.ndarray]]:
    """Ideal and nadir per instance over every recorded archive point."""
    return {
        (name, int(c)): ideal_nadir([group[G].to_numpy(float)])
        for (name, c), group in fronts.groupby(INSTANCE, sort=False)
    }


def hv_curves(results: Results) -> pd.DataFrame:
    """HV of every run at every checkpoint (set, combination, seed, arm, evaluations, seconds)."""
    scales = normalisations(results.fronts)
    seconds = results.checkpoints.set_index(["task", "evaluations"])["seconds"]
    rows = []
    for task, history in results.fronts.groupby("task", sort=False):
        first = history.iloc[0]
        ideal, nadir = scales[(first["set"], int(first["combination"]))]
        entered = history["entered"].to_numpy(int)
        left = history["left"].to_numpy(int)
        points = history[G].to_numpy(float)
        for c in results.protocol.checkpoints:
            front = front_at(entered, left, points, c)
            rows.append(
                {
                    "task": task,
                    "set": first["set"],
                    "combination": int(first["combination"]),
                    "seed": int(first["seed"]),
                    "arm": first["arm"],
                    "evaluations": c,
                    "seconds": float(seconds.get((task, c), np.nan)),
                    "points": len(front),
                    "HV": hypervolume(front, ideal, nadir) if len(front) else 0.0,
                }
            )
    return pd.DataFrame(rows)


def final_hv(curves: pd.DataFrame, budget: int) -> pd.DataFrame:
    """The HV of every run at the full budget."""
    return curves[curves["evaluations"] == budget].reset_index(drop=True)


def samples(
    frame: pd.DataFrame, name: str, arms: list[str], column: str = "HV"
) -> dict[str, np.ndarray]:
    """Per arm, the values of ``column`` of set ``name``, ordered by (combination, seed)."""
    mine = frame[frame["set"] == name].sort_values(["combination", "seed"])
    return {arm: mine[mine["arm"] == arm][column].to_numpy(float) for arm in arms}


def hv_summary(final: pd.DataFrame, sets: list[str], arms: list[str]) -> pd.DataFrame:
    """Mean, sd and count of the final HV per set and arm."""
    rows = []
    for name in sets:
        for arm, values in samples(final, name, arms).items():
            rows.append(
                {
                    "set": name,
                    "arm": arm,
                    "runs": len(values),
                    "mean": float(values.mean()) if len(values) else np.nan,
                    "sd": float(values.std(ddof=1)) if len(values) > 1 else np.nan,
                }
            )
    return pd.DataFrame(rows)


def curve_summary(curves: pd.DataFrame) -> pd.DataFrame:
    """Mean and sd of HV, mean seconds, per set, arm and checkpoint."""
    grouped = curves.groupby(["set", "arm", "evaluations"], sort=False)
    return grouped.agg(
        HV_mean=("HV", "mean"),
        HV_sd=("HV", "std"),
        seconds_mean=("seconds", "mean"),
        runs=("HV", "size"),
    ).reset_index()


def paper_arm_tests(final: pd.DataFrame, name: str) -> tuple[tuple[float, float], list[Comparison]]:
    """Kruskal-Wallis over the paper's four arms and their six Holm-adjusted pairwise tests."""
    arms = [str(a) for a in PAPER_ARMS]
    data = samples(final, name, arms)
    return kruskal(data), pairwise(data)


#: ablations and the hybrid: (first, second, what the comparison isolates)
ABLATIONS: tuple[tuple[Arm, Arm, str], ...] = (
    (Arm.NSGA2_IMPROVED, Arm.NSGA2_NO_ARC, "ARC (NSGA-II improved with vs without)"),
    (Arm.NSGA2_IMPROVED, Arm.NSGA2_BENCHMARK, "guided operators in NSGA-II"),
    (Arm.ALNS_IMPROVED, Arm.ALNS_BENCHMARK, "guided operators in ALNS"),
    (Arm.NSGA2_HYBRID, Arm.NSGA2_IMPROVED, "hybrid (relaxation seeds and repairs) vs improved"),
)


def best_values(results: Results) -> pd.DataFrame:
    """Per run: the best G1..G4 over its final front, with the instance keys."""
    final = results.fronts[results.fronts["left"] == 0]
    best = final.groupby("task", sort=False)[G].min()
    keys = results.runs.set_index("task")[["set", "combination", "seed", "arm"]]
    return keys.join(best, how="inner").reset_index()


@dataclass(frozen=True)
class Ablation:
    """One ablation on one set: the HV test and the best-makespan test, first arm first."""

    what: str
    hv: Comparison
    g2: Comparison
    hv_means: tuple[float, float]
    g2_means: tuple[float, float]


def ablation_tests(
    final: pd.DataFrame, best: pd.DataFrame, name: str, arms: list[str]
) -> list[Ablation]:
    """Each ablation's HV test (Holm over the ablations of the set) and its best-G2 test."""
    chosen = [
        (str(a), str(b), what) for a, b, what in ABLATIONS if str(a) in arms and str(b) in arms
    ]
    if not chosen:
        return []
    hv = samples(final, name, arms)
    hv_tests = pairwise(hv, [(a, b) for a, b, _ in chosen])
    g2 = samples(best, name, arms, "G2")
    g2_tests = pairwise(g2, [(a, b) for a, b, _ in chosen])
    return [
        Ablation(
            what=what,
            hv=h,
            g2=g,
            hv_means=(float(hv[a].mean()), float(hv[b].mean())),
            g2_means=(float(g2[a].mean()), float(g2[b].mean())),
        )
        for (a, b, what), h, g in zip(chosen, hv_tests, g2_tests, strict=True)
    ]


def css_runs(results: Results, arms: list[str]) -> pd.DataFrame:
    """C(row, column) per run pair: the final fronts of two arms on one instance and seed."""
    final = results.fronts[results.fronts["left"] == 0]
    by_task = {task: group[G].to_numpy(float) for task, group in final.groupby("task", sort=False)}
    rows = []
    keys = results.runs.set_index(["set", "combination", "seed", "arm"])["task"]
    for (name, c, seed), _ in results.runs.groupby(["set", "combination", "seed"], sort=False):
        fronts = {
            arm: by_task.get(keys.get((name, c, seed, arm), ""), np.zeros((0, 4))) for arm in arms
        }
        for row in arms:
            for column in arms:
                if row == column or not len(fronts[column]):
                    continue
                rows.append(
                    {
                        "set": name,
                        "combination": c,
                        "seed": seed,
                        "row": row,
                        "column": column,
                        "C": coverage(fronts[row], fronts[column]),
                    }
                )
    return pd.DataFrame(rows)


def css_dominance_test(css: pd.DataFrame, name: str, row: str, column: str) -> Comparison:
    """Paired Wilcoxon of C(row, column) - C(column, row) over the runs of a set."""
    mine = css[css["set"] == name]
    forward = mine[(mine["row"] == row) & (mine["column"] == column)].set_index(
        ["combination", "seed"]
    )["C"]
    backward = mine[(mine["row"] == column) & (mine["column"] == row)].set_index(
        ["combination", "seed"]
    )["C"]
    both = forward.index.intersection(backward.index)
    return paired(forward[both].to_numpy(), backward[both].to_numpy(), (row, column))


def gap_table(results: Results, best: pd.DataFrame) -> pd.DataFrame:
    """Per set and arm: mean certified gap of each objective's best value, and the bounds' proof."""
    if not len(results.bounds):
        return pd.DataFrame()
    bounds = results.bounds.set_index(["set", "combination", "objective"])
    rows = []
    for _, run in best.iterrows():
        for g in G:
            bound = bounds.loc[(run["set"], run["combination"], g)]
            rows.append(
                {
                    "set": run["set"],
                    "arm": run["arm"],
                    "objective": g,
                    "gap": relative_width(float(run[g]), float(bound["bound"])),
                    "proven": bound["status"] == "proven_optimum",
                }
            )
    frame = pd.DataFrame(rows)
    return (
        frame.groupby(["set", "arm", "objective"], sort=False)
        .agg(gap=("gap", "mean"), gap_max=("gap", "max"), proven=("proven", "all"))
        .reset_index()
    )


# --- priority rules -----------------------------------------------------------------------------


def priority_scenario_hv(plans: pd.DataFrame) -> pd.DataFrame:
    """Scenarios planned by both rules, with the HV of each plan's point (per-instance scale)."""
    ok = plans.groupby(["set", "combination", "scenario"])["ok"].transform("all")
    both = plans[ok.astype(bool)].copy()
    both["scenario_HV"] = np.nan
    for _, group in both.groupby(INSTANCE, sort=False):
        ideal, nadir = ideal_nadir([group[G].to_numpy(float)])
        both.loc[group.index, "scenario_HV"] = [
            hypervolume(point[None, :], ideal, nadir) for point in group[G].to_numpy(float)
        ]
    return both


def priority_set_hv(both: pd.DataFrame) -> pd.DataFrame:
    """Per instance and rule: the HV of the rule's point set (one scale per instance)."""
    rows = []
    for (name, c), group in both.groupby(INSTANCE, sort=False):
        ideal, nadir = ideal_nadir([group[G].to_numpy(float)])
        for rule in Rule:
            points = group[group["rule"] == str(rule)][G].to_numpy(float)
            rows.append(
                {
                    "set": name,
                    "combination": c,
                    "rule": str(rule),
                    "HV": hypervolume(points, ideal, nadir),
                }
            )
    return pd.DataFrame(rows)


def priority_pairs(both: pd.DataFrame, name: str, column: str) -> tuple[np.ndarray, np.ndarray]:
    """(proposed, benchmark) values of ``column`` of set ``name``, paired by scenario."""
    mine = both[both["set"] == name].sort_values(["combination", "scenario"])
    proposed = mine[mine["rule"] == str(Rule.PROPOSED)][column].to_numpy(float)
    benchmark = mine[mine["rule"] == str(Rule.BENCHMARK)][column].to_numpy(float)
    return proposed, benchmark


def priority_tests(both: pd.DataFrame, name: str) -> dict[str, Comparison]:
    """Paired Wilcoxon per scenario: scenario HV, G1, G3 and wasted energy (proposed first)."""
    return {
        column: paired(
            *priority_pairs(both, name, column), (str(Rule.PROPOSED), str(Rule.BENCHMARK))
        )
        for column in ("scenario_HV", "G1", "G3", "wasted_energy")
    }


__all__ = ["REFERENCE_LEVEL", "Results"]
