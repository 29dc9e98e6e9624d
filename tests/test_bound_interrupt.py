"""Ctrl-C during `matec bound` keeps the bounds proven so far.

`matec bound` lost everything on Ctrl-C (or SIGTERM): the routing relaxation's rounds and the
makespan bounds already found went up to the CLI's handler, which printed "interrupted". Now
:func:`~matec.bounds.routing.routing_bound` raises
:class:`~matec.bounds.routing.RoutingInterrupted` with the bound its rounds had proven, and
:func:`~matec.bounds.boundset.lower_bound_set` raises
:class:`~matec.bounds.boundset.BoundSetInterrupted` with the bounds found so far; the command
prints them, writes nothing (the set is incomplete) and exits 130.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import INSTANCES
from matec.bounds import boundset, routing
from matec.bounds.arcs import ArcCosts
from matec.bounds.boundset import BoundSetInterrupted, BoundStatus, lower_bound_set
from matec.bounds.routing import RoutingInterrupted, routing_bound
from matec.instance import load_instance
from test_cli_bad_input import run_cli
from test_milp_interrupt import _interrupt_on_call

pytestmark = pytest.mark.solver

REFERENCE = INSTANCES / "paper-10x10-5t-3a.json"  # its routing relaxation solves twice


def _as_kept(bound) -> tuple:
    """A bound without its seconds (the same work gives the same bound)."""
    return (bound.weights, bound.value, bound.method, bound.status, bound.detail)


def test_an_interrupted_routing_bound_keeps_its_first_round(monkeypatch) -> None:
    """Interrupted in its second solve: the first round's bound, not the optimum, at most it."""
    arcs = ArcCosts.from_instance(load_instance(REFERENCE))
    full = routing_bound(arcs, time_limit=40)
    assert full.proven_optimal
    _interrupt_on_call(monkeypatch, routing._Model, "solve", 2)
    with pytest.raises(RoutingInterrupted) as stop:
        routing_bound(arcs, time_limit=40)
    kept = stop.value.bound
    assert not kept.proven_optimal and kept.routes is None
    assert kept.rounds == 1
    assert 0 < kept.value <= full.value


def test_an_interrupted_bound_set_keeps_the_bounds_found_so_far(monkeypatch) -> None:
    """Interrupted in the G2 route-configuration bound: the routing, average, single-task and
    capacity bounds before it, each as the whole set computes it."""
    instance = load_instance(REFERENCE)
    full = [_as_kept(b) for b in lower_bound_set(instance).candidates]
    _interrupt_on_call(monkeypatch, boundset, "_configuration_candidate", 1)
    with pytest.raises(BoundSetInterrupted) as stop:
        lower_bound_set(instance)
    kept = [_as_kept(b) for b in stop.value.bounds]
    assert len(kept) >= 5  # G1, G3 by routing; G2, G4 averages; the single-task ones
    assert kept == full[: len(kept)]


def test_a_routing_interrupt_reaches_the_set_with_its_status(monkeypatch) -> None:
    """The routing bound kept at an interrupt says so: status dual_bound_at_interrupt."""
    _interrupt_on_call(monkeypatch, routing._Model, "solve", 2)
    with pytest.raises(BoundSetInterrupted) as stop:
        lower_bound_set(load_instance(REFERENCE))
    statuses = {next(g for g, w in b.weights.items() if w): b.status for b in stop.value.bounds}
    assert statuses == {"G1": BoundStatus.INTERRUPTED, "G3": BoundStatus.INTERRUPTED}


def test_matec_bound_prints_the_bounds_found_before_ctrl_c(
    monkeypatch, tmp_path: Path, capsys
) -> None:
    """`matec bound` interrupted: exit 130, the bounds so far printed, no file written."""
    _interrupt_on_call(monkeypatch, boundset, "_configuration_candidate", 1)
    out = tmp_path / "bounds"
    code, text, err = run_cli(capsys, ["bound", str(REFERENCE), "--out", str(out)])
    assert code == 130, err
    assert "lower bounds proven before the interrupt" in text
    assert "routing_relaxation" in text and "workstation_capacity" in text
    assert "interrupted:" in err and "nothing written" in err and "Traceback" not in err
    assert list(out.iterdir()) == []  # the folder is made before the work starts
