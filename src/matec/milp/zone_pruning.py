"""Arcs a front's zone cannot use: per-AGV caps on route energy and finish time.

A zone of the epsilon-constraint front (:func:`matec.milp.zones.front_in_model`) bounds some
objectives, ``G_n <= u_n``. Every schedule of the zone is one route per AGV through its network,
and each bound caps every AGV's route on its own:

* ``G4 <= u`` (the largest energy): every AGV's energy ``<= u``;
* ``G3 <= u`` (the total energy): AGV ``a``'s ``<= u - sum_{b != a} E_b``, with ``E_b`` the least
  energy of any route of ``b`` in its network;
* ``G2 <= u``: every AGV finishes by ``u``; ``G1 <= u``: ``a`` by ``u - sum_{b != a} F_b`` (``F_b``
  the earliest finish of ``b``'s routes).

Where the other AGVs' part of every schedule is bounded as a whole (``sum_{b != a} finish_b >=
g1_a``, ``sum_{b != a} energy_b >= g3_a``: the scenario without ``a``, :mod:`matec.milp.subsets`),
the larger of the two sums is taken: both bound the same part of every schedule.

An arc whose least route energy (or earliest finish) through it
(:func:`matec.milp.network.route_minima`) exceeds its AGV's cap lies on no route of any schedule
of the zone, so fixing it to 0 removes no schedule of the zone — the zone's minimiser and its
emptiness are unchanged — while it cuts LP points that mix a cheap and a dear route of one AGV to
meet an energy bound on average.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

#: Fix the arcs a zone's bounds exclude to 0 before its solve (benchmark variant ``noprune``).
PRUNE_ZONES = True


def others_part(
    least: Mapping[str, tuple[float, float]],
    agv: str,
    whole: Mapping[str, tuple[float, float]] | None = None,
) -> tuple[float, float]:
    """The least running time and energy of the AGVs other than ``agv`` together: the sums of
    their own least values (``least``: AGV -> (time, energy)), or the bound of their part as a
    whole where larger (``whole``: AGV -> (G1, G3) of the others, :mod:`matec.milp.subsets`)."""
    time = sum(t for b, (t, _) in least.items() if b != agv)
    energy = sum(e for b, (_, e) in least.items() if b != agv)
    whole_time, whole_energy = (whole or {}).get(agv, (0.0, 0.0))
    return max(time, whole_time), max(energy, whole_energy)


def route_caps(
    minima: dict[str, tuple[Any, Any, Any]],
    limits: dict[str, float],
    others: dict[str, tuple[float, float]] | None = None,
) -> tuple[dict[str, float], dict[str, float]]:
    """Per AGV the largest route energy and the latest finish a schedule with ``G_n <= limits[n]``
    allows (``inf``: no cap); ``others``: AGV -> least G1 and G3 of the other AGVs' part."""
    inf = float("inf")
    least = {
        a: (float(np.min(f, initial=inf)), float(np.min(e, initial=inf)))
        for a, (_, e, f) in minima.items()
    }
    energy = {a: inf for a in minima}
    finish = {a: inf for a in minima}
    for a in minima:
        others_finish, others_energy = others_part(least, a, others)
        if "G4" in limits:
            energy[a] = min(energy[a], limits["G4"])
        if "G3" in limits:
            energy[a] = min(energy[a], limits["G3"] - others_energy)
        if "G2" in limits:
            finish[a] = min(finish[a], limits["G2"])
        if "G1" in limits:
            finish[a] = min(finish[a], limits["G1"] - others_finish)
    return energy, finish


def excluded_columns(
    minima: dict[str, tuple[Any, Any, Any]],
    limits: dict[str, float],
    others: dict[str, tuple[float, float]] | None = None,
) -> Any:
    """The columns (arcs) no schedule with ``G_n <= limits[n]`` uses (module docstring)."""
    energy, finish = route_caps(minima, limits, others)
    out = []
    for a, (cols, least_energy, least_finish) in minima.items():
        over = least_energy > energy[a] + 1e-6 * max(1.0, abs(energy[a]))
        over |= least_finish > finish[a] + 1e-6
        out.append(np.asarray(cols)[over])
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int32)
