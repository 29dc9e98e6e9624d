"""The experiments' figures (PNG): HV box plots per set, budget curves, priority rules."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import NullFormatter, ScalarFormatter  # noqa: E402

from matec.experiments.analysis import samples  # noqa: E402
from matec.experiments.protocol import Rule  # noqa: E402

#: PNG metadata without the matplotlib version, so a rerun writes the same file where it can
METADATA = {"Software": None}


def _save(figure: plt.Figure, path: Path) -> Path:
    figure.tight_layout()
    figure.savefig(path, dpi=110, metadata=METADATA)
    plt.close(figure)
    return path


def hv_boxplot(final: pd.DataFrame, name: str, arms: list[str], path: Path) -> Path:
    """The paper's HV-distribution figure for one set: one box per arm at the full budget."""
    data = samples(final, name, arms)
    figure, axis = plt.subplots(figsize=(8, 3.6))
    axis.boxplot([data[a] for a in arms], showmeans=True)
    axis.set_xticks(range(1, len(arms) + 1), [a.replace("_", "\n", 1) for a in arms], fontsize=8)
    axis.set_ylabel("HV (normalised per instance)")
    runs = len(next(iter(data.values()))) if data else 0
    axis.set_title(f"{name}: HV of the final fronts ({runs} runs per algorithm)", fontsize=10)
    axis.grid(axis="y", alpha=0.3)
    return _save(figure, path)


def budget_curves(summary: pd.DataFrame, sets: list[str], arms: list[str], path: Path) -> Path:
    """Mean HV (+- sd) against evaluations and against seconds, one row of panels per set."""
    figure, axes = plt.subplots(len(sets), 2, figsize=(11, 3.4 * len(sets)), squeeze=False)
    for row, name in enumerate(sets):
        mine = summary[summary["set"] == name]
        for arm in arms:
            curve = mine[mine["arm"] == arm].sort_values("evaluations")
            x, y, sd = curve["evaluations"], curve["HV_mean"], curve["HV_sd"].fillna(0)
            (line,) = axes[row, 0].plot(x, y, marker="o", ms=3, label=arm)
            axes[row, 0].fill_between(x, y - sd, y + sd, color=line.get_color(), alpha=0.12)
            axes[row, 1].plot(curve["seconds_mean"], y, marker="o", ms=3, color=line.get_color())
        for col, label in enumerate(("evaluations", "seconds (mean wall time of the runs)")):
            axes[row, col].set_xscale("log")
            axes[row, col].xaxis.set_major_formatter(ScalarFormatter())
            axes[row, col].xaxis.set_minor_formatter(NullFormatter())
            axes[row, col].set_xlabel(label)
            axes[row, col].set_ylabel("HV")
            axes[row, col].set_title(name, fontsize=10)
            axes[row, col].grid(alpha=0.3)
        budgets = sorted(int(v) for v in mine["evaluations"].unique())
        axes[row, 0].set_xticks(budgets, [str(v) for v in budgets])
    axes[0, 0].legend(fontsize=7)
    return _save(figure, path)


def priority_differences(both: pd.DataFrame, sets: list[str], path: Path) -> Path:
    """Per set, box plots of the per-scenario differences proposed - benchmark (G1, wasted kJ)."""
    figure, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for axis, column, unit in ((axes[0], "G1", "s"), (axes[1], "wasted_energy", "kJ")):
        title = column.replace("_", " ")
        scale = 1000.0 if unit == "kJ" else 1.0
        data = []
        for name in sets:
            mine = both[both["set"] == name].sort_values(["combination", "scenario"])
            proposed = mine[mine["rule"] == str(Rule.PROPOSED)][column].to_numpy(float)
            benchmark = mine[mine["rule"] == str(Rule.BENCHMARK)][column].to_numpy(float)
            data.append((proposed - benchmark) / scale)
        axis.boxplot(data, showmeans=True)
        axis.axhline(0, color="grey", lw=0.8)
        axis.set_xticks(
            range(1, len(sets) + 1), [n.removeprefix("paper-21x47-") for n in sets], fontsize=7
        )
        axis.set_ylabel(f"proposed - benchmark ({unit})")
        axis.set_title(f"{title} per scenario (below 0: the proposed rule is better)", fontsize=10)
        axis.grid(axis="y", alpha=0.3)
    return _save(figure, path)
