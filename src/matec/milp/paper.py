"""The paper's MATEC model (Kokhahi & Kurz, Section 3), corrected, as a Pyomo ConcreteModel.

Variables carry the paper's names so that code and paper can be read side by side:

=====================  ===================================================================
``y[a,l,l2,s,t]``      1 if AGV ``a`` goes from location ``l`` to ``l2`` (``l2 == l``: waits)
                       during second ``t`` with load status ``s`` (0 unloaded, 1 loaded)
``r[a,k]``             1 if task ``k`` is assigned to AGV ``a``
``S[a,k1,k2]``         1 if ``a`` serves ``k1`` immediately before ``k2``; node ``I`` is the
                       AGV's depot ``I^a`` (``S[a,I,k]``: first task, ``S[a,k,I]``: last task,
                       ``S[a,I,I]``: idle AGV)
``b[a,k,w,t]``         1 if the waiting arc of ``a`` at workstation ``w`` in second ``t`` is
                       associated with task ``k`` as the first second of its station dwell
``xs[k]``, ``xb[k]``   the second the lift dwell (``x^s``) / the release dwell (``x^b``) of ``k``
                       starts; ``xw[k]`` the same for the station dwell (new)
``lift[a,k,t]``,       1 if the lift / release dwell of ``k`` by ``a`` starts at second ``t``
``release[a,k,t]``     (new: the paper marks services by "entering" arcs, see corrections)
``park[a,l,t]``        1 if ``a`` has finished and sits at ``l`` at time ``t`` (new)
=====================  ===================================================================

Each constraint is named after the paper's equation label it implements or corrects
(``eq2_start``, ``eq17_vertex``, ...); constraints the paper lacks have descriptive names.
``models/paper.md`` gives the mathematics and ``models/corrections.md`` every correction.

Two modes: ``scenario`` given (assignment ``r`` and sequence ``S`` fixed from it) or
``scenario=None`` (assignment free; tiny instances only). The model has no objective: the solve
layer (:mod:`matec.milp.solve`) adds it on top of :attr:`BuiltModel.finish` / ``energy``.

The sets and the pruned networks live in :mod:`matec.milp.paper_data`. The builder stays one
class over ~500 lines on purpose: its constraint families follow Section 3 in the paper's order,
each method named after the equations it implements, so that model and paper read side by side.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from typing import Any

from matec.grid import Cell
from matec.instance import Instance
from matec.milp.formulation import BuiltModel
from matec.milp.paper_data import (
    DEPOT,
    LOADED,
    UNLOADED,
    Arc,
    PaperData,
    cell_name,
)
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule


# ----- the Pyomo model ---------------------------------------------------------------------------
class _Builder:
    """Declares the variables and constraints of the corrected paper model on a ConcreteModel."""

    def __init__(self, data: PaperData) -> None:
        import pyomo.environ as pyo

        self.pyo = pyo
        self.data = data
        self.m = pyo.ConcreteModel(name="matec_paper")
        self._index_arcs()

    # -- index look-ups ----------------------------------------------------------------------------
    def _index_arcs(self) -> None:
        d = self.data
        self.y_keys: list[tuple[str, str, str, int, int]] = []
        self.out_arcs: dict[tuple, list] = defaultdict(list)  # (a, c, s, t) -> y keys leaving
        self.in_arcs: dict[tuple, list] = defaultdict(list)  # (a, c, s, t) -> y keys arriving at t
        self.entries: dict[tuple, list] = defaultdict(list)  # (a, c, t) -> moves in, arriving t+1
        self.occupancy: dict[tuple, list] = defaultdict(list)  # (c, t) -> [(a, key)] out arcs
        self.swaps: dict[tuple, list] = defaultdict(list)  # (edge, t) -> [(a, key)]
        self.arc_of_key: dict[tuple, Arc] = {}
        for a, net in d.nets.items():
            for arc in net.arcs:
                c, c2, s, t = arc
                key = (a, cell_name(c), cell_name(c2), s, t)
                self.y_keys.append(key)
                self.arc_of_key[key] = arc
                self.out_arcs[(a, c, s, t)].append(key)
                self.in_arcs[(a, c2, s, t + 1)].append(key)
                self.occupancy[(c, t)].append((a, key))
                if c != c2:
                    self.entries[(a, c2, t)].append(key)
                    self.swaps[(min(c, c2), max(c, c2), t)].append((a, key))

    def r(self, a: str, k: str) -> Any:
        """``r[a,k]``: a constant in fixed mode, a variable in free mode."""
        if self.data.fixed:
            return 1 if k in self.data.nets[a].tasks else 0
        return self.m.r[a, k]

    def S(self, a: str, k1: str, k2: str) -> Any:
        """``S[a,k1,k2]``: a constant in fixed mode, a variable in free mode."""
        if self.data.fixed:
            return 1 if (k1, k2) in self.data.sequence_pairs(a) else 0
        return self.m.S[a, k1, k2]

    # -- variables --------------------------------------------------------------------------------
    def variables(self) -> None:
        """y, r, S, b, xs, xb, xw and the service / parking indicators."""
        pyo, d, m = self.pyo, self.data, self.m
        m.y = pyo.Var(
            pyo.Set(initialize=self.y_keys, dimen=5, ordered=True),
            domain=pyo.Binary,
            doc="y[a,l,l',s,t]: AGV a goes l -> l' with load status s during second t",
        )
        r_keys = [(a, k) for a in d.agvs for k in d.tasks]
        m.r = pyo.Var(
            pyo.Set(initialize=r_keys, dimen=2),
            domain=pyo.Binary,
            doc="r[a,k]: task k is assigned to AGV a",
        )
        s_keys = [(a, k1, k2) for a in d.agvs for k1, k2 in d.sequence_pairs(a)]
        m.S = pyo.Var(
            pyo.Set(initialize=s_keys, dimen=3),
            domain=pyo.Binary,
            doc="S[a,k1,k2]: AGV a serves k1 immediately before k2 (I = depot)",
        )
        if d.fixed:
            for a, k in r_keys:
                m.r[a, k].fix(self.r(a, k))
            for key in s_keys:
                m.S[key].fix(1)
        else:  # a task outside K_a (pruned away) is never a's
            for a, k in r_keys:
                if k not in d.nets[a].tasks:
                    m.r[a, k].fix(0)
        lift = [(a, k, t) for a, n in d.nets.items() for k, ts in n.lift_times.items() for t in ts]
        rel = [
            (a, k, t) for a, n in d.nets.items() for k, ts in n.release_times.items() for t in ts
        ]
        stat = [
            (a, k, w, t)
            for a, n in d.nets.items()
            for (k, w), ts in n.station_times.items()
            for t in ts
        ]
        park = [(a, cell_name(c), t) for a, n in d.nets.items() for c, t in n.park]
        m.lift = pyo.Var(
            pyo.Set(initialize=lift, dimen=3),
            domain=pyo.Binary,
            doc="lift[a,k,t]: the lift dwell of k by a starts at second t",
        )
        m.release = pyo.Var(
            pyo.Set(initialize=rel, dimen=3),
            domain=pyo.Binary,
            doc="release[a,k,t]: the release dwell of k by a starts at second t",
        )
        m.b = pyo.Var(
            pyo.Set(initialize=stat, dimen=4),
            domain=pyo.Binary,
            doc="b[a,k,w,t]: the station dwell of k by a at w starts at second t",
        )
        m.park = pyo.Var(
            pyo.Set(initialize=park, dimen=3),
            domain=pyo.Binary,
            doc="park[a,l,t]: a has finished and sits at l at time t",
        )
        # (eq162)-(eq165): sign restrictions of xs, xb (and xw)
        m.xs = pyo.Var(d.tasks, domain=pyo.NonNegativeReals, doc="xs[k]: start of the lift of k")
        m.xb = pyo.Var(d.tasks, domain=pyo.NonNegativeReals, doc="xb[k]: start of the release of k")
        m.xw = pyo.Var(
            d.tasks, domain=pyo.NonNegativeReals, doc="xw[k]: start of the station dwell"
        )
        m.never = pyo.Var(bounds=(0, 0), doc="stands in for a constant row that cannot hold")

    # -- helpers ----------------------------------------------------------------------------------
    def _sum(self, keys: Iterable[Any], var: Any) -> Any:
        """``sum of var[k]`` (0 for no keys; plain ``sum`` is fastest for Pyomo's short sums)."""
        terms = [var[k] for k in keys]
        if not terms:
            return 0
        return terms[0] if len(terms) == 1 else sum(terms[1:], terms[0])

    @staticmethod
    def _get(var: Any, key: tuple) -> Any:
        """``var[key]``, or 0 where the index was pruned (Pyomo's IndexedVar has no ``get``)."""
        return var[key] if key in var else 0  # noqa: SIM401 (IndexedVar has no get)

    def _park(self, a: str, c: Cell, t: int) -> Any:
        return self._get(self.m.park, (a, cell_name(c), t))

    def _lift(self, a: str, k: str, t: int) -> Any:
        return self._get(self.m.lift, (a, k, t))

    def _release(self, a: str, k: str, t: int) -> Any:
        return self._get(self.m.release, (a, k, t))

    def _cum(self, var: Any, a: str, k: str, until: int, times: list[int]) -> Any:
        """``sum over t <= until of var[a,k,t]``."""
        return self._sum(((a, k, t) for t in times if t <= until), var)

    def _constraint(self, name: str, rows: list[tuple[tuple, Any]], doc: str) -> None:
        """Add an indexed constraint ``name`` from ``(index, relational expression)`` rows.

        Rows that are constant (no variable left after pruning) are checked here: a true one is
        dropped, a false one becomes ``never >= 1`` so that the model is infeasible, not broken.
        """
        pyo = self.pyo
        exprs: dict[Any, Any] = {}
        for index, expr in rows:
            if expr is True:
                continue
            if expr is False:
                expr = self.m.never >= 1
            exprs[index if len(index) > 1 else index[0]] = expr
        dim = len(rows[0][0]) if rows else 1
        index_set = pyo.Set(initialize=list(exprs), dimen=dim, ordered=True)
        comp = pyo.Constraint(
            index_set, rule=lambda _m, *i: exprs[i if len(i) > 1 else i[0]], doc=doc
        )
        setattr(self.m, name, comp)

    # -- (25)-(29): assignment and sequence --------------------------------------------------------
    def assignment(self) -> None:
        """(25)-(29): each task to one AGV, one predecessor and successor, same AGV, depot flow."""
        d = self.data
        if d.fixed:
            return  # r and S are data (fixed variables); the constraints hold by construction
        m = self.m
        nodes = {a: (DEPOT, *d.nets[a].tasks) for a in d.agvs}
        pairs = {a: set(d.sequence_pairs(a)) for a in d.agvs}
        self._constraint(
            "eq25_assign",
            [((k,), sum(m.r[a, k] for a in d.agvs) == 1) for k in d.tasks],
            "(25) each task has one AGV",
        )
        self._constraint(
            "eq28_predecessor",
            [
                (
                    (k2,),
                    sum(m.S[a, k1, k2] for a in d.agvs for k1 in nodes[a] if (k1, k2) in pairs[a])
                    == 1,
                )
                for k2 in d.tasks
            ],
            "(28) each task has exactly one predecessor (task or depot)",
        )
        self._constraint(
            "eq29_successor",
            [
                (
                    (k1,),
                    sum(m.S[a, k1, k2] for a in d.agvs for k2 in nodes[a] if (k1, k2) in pairs[a])
                    == 1,
                )
                for k1 in d.tasks
            ],
            "(29) each task has exactly one successor (task or depot)",
        )
        self._constraint(
            "eq26_sequence_from_own_task",
            [
                ((a, k1, k2), m.S[a, k1, k2] <= m.r[a, k1])
                for a in d.agvs
                for k1, k2 in sorted(pairs[a])
                if k1 != DEPOT
            ],
            "(26) corrected: S[a,k1,k2] <= r[a,k1] per AGV",
        )
        self._constraint(
            "eq27_sequence_to_own_task",
            [
                ((a, k1, k2), m.S[a, k1, k2] <= m.r[a, k2])
                for a in d.agvs
                for k1, k2 in sorted(pairs[a])
                if k2 != DEPOT
            ],
            "(27) corrected: S[a,k1,k2] <= r[a,k2] per AGV",
        )
        self._constraint(
            "eq28b_depot_left_once",
            [
                ((a,), sum(m.S[a, DEPOT, k] for k in nodes[a] if (DEPOT, k) in pairs[a]) == 1)
                for a in d.agvs
            ],
            "new: each AGV leaves its depot node once (S[a,I,I]: idle)",
        )
        self._constraint(
            "eq29b_depot_entered_once",
            [
                ((a,), sum(m.S[a, k, DEPOT] for k in nodes[a] if (k, DEPOT) in pairs[a]) == 1)
                for a in d.agvs
            ],
            "new: each AGV's sequence ends at its depot node once",
        )

    # -- (2), (6), (9): start, one arc per second, flow --------------------------------------------
    def routing(self) -> None:
        """(2) start at the depot, (6) one arc or parked per second, (9) flow with load status."""
        d, m = self.data, self.m
        T = d.horizon
        self._constraint(
            "eq2_start",
            [
                (
                    (a,),
                    self._sum(self.out_arcs[(a, n.depot, UNLOADED, 0)], m.y)
                    + self._park(a, n.depot, 0)
                    == 1,
                )
                for a, n in d.nets.items()
            ],
            "(2) every AGV leaves its depot unloaded at t = 0 (or parks there)",
        )
        by_time: dict[tuple[str, int], list] = defaultdict(list)
        for key in self.y_keys:
            by_time[(key[0], key[4])].append(key)
        parks: dict[tuple[str, int], list] = defaultdict(list)
        for key in m.park:
            parks[(key[0], key[2])].append(key)
        self._constraint(
            "eq6_one_arc",
            [
                ((a, t), self._sum(by_time[(a, t)], m.y) + self._sum(parks[(a, t)], m.park) == 1)
                for a in d.agvs
                for t in range(T)
            ],
            "(6) at every second an AGV is on exactly one arc, or has finished",
        )
        rows = []
        for a, net in d.nets.items():
            for c in sorted(net.cells):
                task = d.task_of_cell.get(c)
                for s in (UNLOADED, LOADED):
                    for t in range(0 if (c, s) != (net.depot, UNLOADED) else 1, T + 1):
                        lhs = self._sum(self.in_arcs[(a, c, s, t)], m.y)
                        rhs = self._sum(self.out_arcs[(a, c, s, t)], m.y)
                        if s == UNLOADED:
                            lhs += self._park(a, c, t - 1)
                            rhs += self._park(a, c, t)
                        if task is not None:
                            lift_end, rel_end = (
                                self._lift(a, task, t - d.tau_l),
                                self._release(a, task, t - d.tau_p),
                            )
                            if s == UNLOADED:
                                lhs += rel_end
                                rhs += lift_end
                            else:
                                lhs += lift_end
                                rhs += rel_end
                        if _is_zero(lhs) and _is_zero(rhs):
                            continue
                        rows.append(((a, cell_name(c), s, t), lhs == rhs))
        self._constraint(
            "eq9_flow",
            rows,
            "(7)-(9) corrected: flow balance per node and load "
            "status; the status changes only at the end of a lift or release dwell",
        )
        self._constraint(
            "park_absorbing",
            [
                ((a, c, t), m.park[a, c, t - 1] <= m.park[a, c, t])
                for (a, c, t) in m.park
                if (a, c, t - 1) in m.park
            ],
            "new: a finished AGV stays finished where it is",
        )
        self._finish_rules()
        self._constraint(
            "finish_by_deadline",
            [
                ((a,), sum(self._park(a, c, n.deadline) for c in {cc for cc, _ in n.park}) == 1)
                for a, n in d.nets.items()
            ],
            "new: every AGV has finished by its deadline",
        )

    def _finish_rules(self) -> None:
        """Where and when an AGV may finish (PROBLEM.md: depot, or the end of its last release)."""
        d, m = self.data, self.m
        last, release_end, idle = [], [], []
        for a, net in d.nets.items():
            if net.may_idle and (a, cell_name(net.depot), 0) in m.park:
                idle.append(((a,), m.park[a, cell_name(net.depot), 0] >= self.S(a, DEPOT, DEPOT)))
            if d.return_to_depot:
                continue
            if net.may_idle:
                home = cell_name(net.depot)
                last += [
                    ((a, DEPOT, t), m.park[a, home, t] <= self.S(a, DEPOT, DEPOT))
                    for c, t in net.park
                    if c == net.depot
                ]
            for k in net.tasks:
                c = cell_name(d.pod[k])
                for t in range(d.horizon + 1):
                    if (a, c, t) not in m.park:
                        continue
                    last.append(((a, k, t), m.park[a, c, t] <= self.S(a, k, DEPOT)))
                    release_end.append(
                        (
                            (a, k, t),
                            m.park[a, c, t] - self._park(a, d.pod[k], t - 1)
                            <= self._release(a, k, t - d.tau_p),
                        )
                    )
        self._constraint("idle_stays_home", idle, "new: an idle AGV finishes at t = 0 at its depot")
        self._constraint(
            "park_at_last_pod",
            last,
            "new (no return to depot): an AGV finishes at the pod of its last task",
        )
        self._constraint(
            "park_at_release_end",
            release_end,
            "new (no return to depot): ... exactly when its last release ends",
        )

    def _coverage(
        self, a: str, c: str, s: int, starts: list[Any], length: int
    ) -> list[tuple[tuple, Any]]:
        """Rows ``y[a,c,c,s,t'] >= sum of the dwell starts t with t <= t' < t + length``.

        At most one dwell of an AGV covers a second, so the sum is 0 or 1 in integer solutions;
        summing (instead of one row per start) keeps fractional starts from sharing waits.
        """
        m = self.m
        by_time: dict[int, list[Any]] = defaultdict(list)
        for var in starts:
            t = var.index()[-1]
            for t2 in range(t, t + length):
                by_time[t2].append(var)
        return [((a, c, t2), m.y[a, c, c, s, t2] >= sum(vs)) for t2, vs in sorted(by_time.items())]

    # -- (3), (4), (11)-(16), (19), (20), (36): services and their times -----------------------
    def services(self) -> None:
        """Dwells, their counts, their times and the order of the tasks."""
        d, m = self.data, self.m
        rows_l, rows_r, rows_w = [], [], []
        for a, net in d.nets.items():
            for k in net.tasks:
                c = cell_name(d.pod[k])
                rows_l += self._coverage(
                    a, c, UNLOADED, [m.lift[a, k, t] for t in net.lift_times[k]], d.tau_l
                )
                rows_r += self._coverage(
                    a, c, LOADED, [m.release[a, k, t] for t in net.release_times[k]], d.tau_p
                )
            for w, wc in d.station.items():
                starts = [m.b[a, k, w, t] for k in net.tasks for t in net.station_times[(k, w)]]
                rows_w += self._coverage(a, cell_name(wc), LOADED, starts, d.tau_w)
        self._constraint(
            "eq12_lift_dwell",
            rows_l,
            "(12) corrected: the lift dwell of k keeps "
            "the AGV waiting unloaded at the pod for tau_l seconds",
        )
        self._constraint(
            "eq12_release_dwell",
            rows_r,
            "(12) corrected: the release dwell of k "
            "keeps the AGV waiting loaded at the pod for tau_p seconds",
        )
        self._constraint(
            "eq11_station_dwell",
            rows_w,
            "(11) corrected: a station dwell keeps the AGV waiting loaded at w for tau_w seconds",
        )
        own = [(a, k) for a in d.agvs for k in d.nets[a].tasks]
        self._constraint(
            "eq3_lift_once",
            [
                (
                    (a, k),
                    self._sum(((a, k, t) for t in d.nets[a].lift_times[k]), m.lift) == self.r(a, k),
                )
                for a, k in own
            ],
            "(3) corrected: the pod of k is lifted once, by its AGV",
        )
        self._constraint(
            "eq4_return_once",
            [
                (
                    (a, k),
                    self._sum(((a, k, t) for t in d.nets[a].release_times[k]), m.release)
                    == self.r(a, k),
                )
                for a, k in own
            ],
            "(4) corrected: the pod of k is returned once, by its AGV",
        )
        self._constraint(
            "eq13_station_once",
            [
                (
                    (a, k),
                    self._sum(
                        ((a, k, w, t) for w in d.station for t in d.nets[a].station_times[(k, w)]),
                        m.b,
                    )
                    == self.r(a, k),
                )
                for a, k in own
            ],
            "(13) corrected: task k gets one station dwell, by its AGV",
        )
        self._constraint(
            "eq14_lift_time",
            [
                (
                    (k,),
                    m.xs[k]
                    == sum(
                        t * m.lift[a, k, t]
                        for a in d.agvs
                        if k in d.nets[a].tasks
                        for t in d.nets[a].lift_times[k]
                    ),
                )
                for k in d.tasks
            ],
            "(14) corrected: xs[k] is the second the lift dwell of k starts",
        )
        self._constraint(
            "eq15_return_time",
            [
                (
                    (k,),
                    m.xb[k]
                    == sum(
                        t * m.release[a, k, t]
                        for a in d.agvs
                        if k in d.nets[a].tasks
                        for t in d.nets[a].release_times[k]
                    ),
                )
                for k in d.tasks
            ],
            "(15) corrected: xb[k] is the second the release dwell of k starts",
        )
        self._constraint(
            "eq13_station_time",
            [
                (
                    (k,),
                    m.xw[k]
                    == sum(
                        t * m.b[a, k, w, t]
                        for a in d.agvs
                        if k in d.nets[a].tasks
                        for w in d.station
                        for t in d.nets[a].station_times[(k, w)]
                    ),
                )
                for k in d.tasks
            ],
            "new: xw[k] is the second the station dwell of k starts",
        )
        self._constraint(
            "eq19_station_after_lift",
            [((k,), m.xw[k] >= m.xs[k] + d.tau_l + d.station_distance(k)) for k in d.tasks],
            "(19) corrected: the station dwell follows the lift and the walk to a station",
        )
        self._constraint(
            "eq20_station_before_return",
            [((k,), m.xw[k] + d.tau_w + d.station_distance(k) <= m.xb[k]) for k in d.tasks],
            "(20) corrected: the release follows the station dwell and the walk back",
        )
        self._constraint(
            "eq16_return_after_lift",
            [
                ((k,), m.xb[k] >= m.xs[k] + d.tau_l + d.tau_w + 2 * d.station_distance(k))
                for k in d.tasks
            ],
            "(16) strengthened: the pod is returned after it was lifted",
        )
        rows = []
        for a in d.agvs:
            for k1, k2 in d.sequence_pairs(a):
                if DEPOT in (k1, k2):
                    continue
                gap = d.tau_p + d.pod_distance(k1, k2)
                big_m = 0 if d.fixed else d.horizon + gap
                rows.append(
                    ((a, k1, k2), m.xb[k1] + gap <= m.xs[k2] + big_m * (1 - self.S(a, k1, k2)))
                )
        self._constraint(
            "eq36_sequence",
            rows,
            "(36) corrected: the next task starts after the release dwell of k1",
        )

    # -- valid inequalities (option ``strengthen``) ----------------------------------------------
    def valid_inequalities(self) -> None:
        """Rows implied by the integer model that tighten its LP relaxation (not in the paper).

        ``load_status_by_events``: the AGV is loaded in second t exactly when it carries a pod,
        i.e. when a lift has ended and its release has not. ``event_precedence``: the cumulative
        (time-indexed) form of (19), (20) and (36): an event cannot have started by t unless the
        event before it started at least ``gap`` seconds earlier.
        """
        d, m = self.data, self.m
        loaded_at: dict[tuple[str, int], list] = defaultdict(list)
        for key in self.y_keys:
            if key[3] == LOADED:
                loaded_at[(key[0], key[4])].append(key)
        rows: list[tuple[tuple[Any, ...], Any]] = []
        for a, net in d.nets.items():
            for t in range(d.horizon):
                carried = sum(
                    self._cum(m.lift, a, k, t - d.tau_l, net.lift_times[k])
                    - self._cum(m.release, a, k, t - d.tau_p, net.release_times[k])
                    for k in net.tasks
                )
                rows.append(((a, t), self._sum(loaded_at[(a, t)], m.y) == carried))
        self._constraint(
            "load_status_by_events",
            rows,
            "valid: loaded in second t iff a lift has ended and its release not",
        )
        rows = []
        for a in d.agvs:
            for name, before, after, gap in self._event_chain(a):
                for t in range(d.horizon + 1):
                    later = self._sum((kk for kk, tt in after if tt <= t), _Flat(m))
                    if _is_zero(later):
                        continue
                    earlier = self._sum((kk for kk, tt in before if tt <= t - gap), _Flat(m))
                    rows.append(((a, name, t), later <= earlier))
        self._constraint(
            "event_precedence",
            rows,
            "valid: time-indexed precedence between consecutive events of an AGV",
        )

    def _event_chain(self, a: str) -> list[tuple[str, list, list, int]]:
        """Consecutive service starts ``(name, before, after, minimal gap)`` of AGV ``a``.

        ``before`` / ``after`` list ``(component key, t)`` pairs of the start indicators.
        """
        d, net = self.data, self.data.nets[a]

        def lifts(k: str) -> list:
            return [(("lift", (a, k, t)), t) for t in net.lift_times[k]]

        def stations(k: str) -> list:
            return [(("b", (a, k, w, t)), t) for w in d.station for t in net.station_times[(k, w)]]

        def releases(k: str) -> list:
            return [(("release", (a, k, t)), t) for t in net.release_times[k]]

        chain = []
        for k in net.tasks:
            dw = d.station_distance(k)
            chain.append((f"{k}_station", lifts(k), stations(k), d.tau_l + dw))
            chain.append((f"{k}_release", stations(k), releases(k), d.tau_w + dw))
        if d.fixed:
            for k1, k2 in zip(net.tasks, net.tasks[1:], strict=False):
                gap = d.tau_p + d.pod_distance(k1, k2)
                chain.append((f"{k2}_lift", releases(k1), lifts(k2), gap))
        return chain

    # -- (7), (8): the movement rule --------------------------------------------------------------
    def movement_rule(self) -> None:
        """Service cells only as origin or destination of the current leg (PROBLEM.md)."""
        d, m = self.data, self.m
        after, before, own = [], [], []
        for a, net in d.nets.items():
            for k1, k2 in d.sequence_pairs(a):
                if DEPOT not in (k1, k2):
                    s_term = 0 if d.fixed else 1 - self.S(a, k1, k2)
                    rel, lif = net.release_times[k1], net.lift_times[k2]
                    for t in range(d.horizon):
                        enter_k2 = self.entries.get((a, d.pod[k2], t))
                        if enter_k2:
                            after.append(
                                (
                                    (a, k1, k2, t),
                                    self._sum(enter_k2, m.y)
                                    <= self._cum(m.release, a, k1, t + 1 - d.tau_p, rel) + s_term,
                                )
                            )
                        enter_k1 = self.entries.get((a, d.pod[k1], t))
                        if enter_k1:
                            before.append(
                                (
                                    (a, k1, k2, t),
                                    self._sum(enter_k1, m.y) + self._cum(m.lift, a, k2, t, lif)
                                    <= 1 + s_term,
                                )
                            )
            if not d.fixed:
                for k in net.tasks:
                    for t in range(d.horizon):
                        enter = self.entries.get((a, d.pod[k], t))
                        if enter:
                            own.append(((a, k, t), self._sum(enter, m.y) <= m.r[a, k]))
        self._constraint(
            "eq8a_pod_after_predecessor",
            after,
            "(8) corrected: pod k2 is entered only after its predecessor's release",
        )
        self._constraint(
            "eq8b_pod_before_successor",
            before,
            "(8) corrected: pod k1 is not entered once the next lift has started",
        )
        if not d.fixed:
            self._constraint(
                "eq8c_pod_of_own_task",
                own,
                "(8) corrected: an AGV enters only the pods of its own tasks",
            )
        if len(d.station) > 1:
            self._station_rule()

    def _station_rule(self) -> None:
        """(7) corrected: a loaded AGV enters only the workstation chosen for the pod it carries."""
        d, m = self.data, self.m
        rows = []
        for a, net in d.nets.items():
            for w, wc in d.station.items():
                for k in net.tasks:
                    chosen = self._sum(((a, k, w, t) for t in net.station_times[(k, w)]), m.b)
                    for t in range(d.horizon):
                        enter = self.entries.get((a, wc, t))
                        if not enter:
                            continue
                        carried = self._cum(
                            m.lift, a, k, t - d.tau_l, net.lift_times[k]
                        ) - self._cum(m.release, a, k, t - d.tau_p, net.release_times[k])
                        rows.append(((a, w, k, t), self._sum(enter, m.y) <= 1 - carried + chosen))
        self._constraint(
            "eq7_station_of_carried_task",
            rows,
            "(7) corrected: entering w while carrying k needs w to be k's station",
        )

    # -- (17), (18): collisions ------------------------------------------------------------------
    def conflicts(self) -> None:
        """(17) vertex and (18) swap conflicts, per cell / edge and second."""
        d, m = self.data, self.m
        park_at: dict[tuple[Cell, int], list] = defaultdict(list)
        for a, n in d.nets.items():
            for c, t in n.park:
                park_at[(c, t)].append((a, (a, cell_name(c), t)))
        rows: list[tuple[tuple[Any, ...], Any]] = []
        for c, t in sorted(set(self.occupancy) | set(park_at)):
            users = self.occupancy.get((c, t), []) + park_at.get((c, t), [])
            if len({a for a, _ in users}) < 2:
                continue
            expr = self._sum((k for _, k in self.occupancy.get((c, t), [])), m.y) + self._sum(
                (k for _, k in park_at.get((c, t), [])), m.park
            )
            rows.append(((cell_name(c), t), expr <= 1))
        self._constraint("eq17_vertex", rows, "(17) corrected: at most one AGV per cell and second")
        rows = []
        for (u, v, t), users in sorted(self.swaps.items()):
            if len({a for a, _ in users}) < 2:
                continue
            rows.append(
                ((cell_name(u), cell_name(v), t), self._sum((k for _, k in users), m.y) <= 1)
            )
        self._constraint("eq18_swap", rows, "(18) corrected: no two AGVs swap cells in one second")

    # -- objectives' parts ------------------------------------------------------------------------
    def expressions(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """Per-AGV running time and energy (the parts of objectives (1)-(4))."""
        d, m = self.data, self.m
        p = d.instance.parameters
        rate = {UNLOADED: p.energy_unloaded, LOADED: p.energy_loaded}
        per_metre = p.energy_model == "per_metre"
        arcs_of: dict[str, list] = defaultdict(list)
        for key in self.y_keys:
            arcs_of[key[0]].append(key)
        finish = {a: self._sum(arcs_of[a], m.y) for a in d.agvs}
        energy = {
            a: self.pyo.quicksum(
                rate[key[3]] * m.y[key]
                for key in arcs_of[a]
                if not (per_metre and key[1] == key[2])
            )
            for a in d.agvs
        }
        return finish, energy


class _Flat:
    """Look up ``(component name, index)`` keys on a model (for mixed sums of indicators)."""

    def __init__(self, m: Any) -> None:
        self.m = m

    def __getitem__(self, key: tuple[str, tuple]) -> Any:
        return getattr(self.m, key[0])[key[1]]


def _is_zero(expr: Any) -> bool:
    return isinstance(expr, int | float) and expr == 0


# ----- extraction --------------------------------------------------------------------------------
def _on(var: Any) -> bool:
    value = var.value
    return value is not None and value > 0.5


def encode_schedule(builder: _Builder, schedule: Schedule) -> None:
    """Set every variable to the values that describe ``schedule`` (warm start, or a test that a
    valid schedule is a solution of the model: completeness). Arcs missing from the (pruned)
    network raise ``KeyError``."""
    d, m = builder.data, builder.m
    for var in (m.y, m.lift, m.release, m.b, m.park):
        for v in var.values():
            v.set_value(0)
    p = d.instance.parameters
    for route in schedule.agvs:
        a = route.id
        lifts = {e.task: e.t for e in route.events if e.kind == "lift"}
        releases = {e.task: e.t for e in route.events if e.kind == "release"}
        loaded = [(lifts[k] + p.lift_time, releases[k] + p.release_time) for k in lifts]
        for t in range(route.finish):
            s = int(any(lo <= t < hi for lo, hi in loaded))
            here, there = cell_name(route.positions[t]), cell_name(route.positions[t + 1])
            m.y[a, here, there, s, t].set_value(1)
        for t in range(route.finish, d.horizon + 1):
            m.park[a, cell_name(route.positions[-1]), t].set_value(1)
        for e in route.events:
            if e.kind == "lift":
                m.lift[a, e.task, e.t].set_value(1)
            elif e.kind == "release":
                m.release[a, e.task, e.t].set_value(1)
            else:
                m.b[a, e.task, e.station, e.t].set_value(1)
        if not d.fixed:
            for k in d.tasks:
                m.r[a, k].set_value(int(k in route.tasks))
            seq = (DEPOT, *route.tasks, DEPOT) if route.tasks else (DEPOT, DEPOT)
            pairs = set(zip(seq, seq[1:], strict=False))
            for k1, k2 in d.sequence_pairs(a):
                m.S[a, k1, k2].set_value(int((k1, k2) in pairs))
    for k in d.tasks:
        for var, kind in ((m.xs, "lift"), (m.xb, "release"), (m.xw, "station")):
            var[k].set_value(
                next(e.t for r in schedule.agvs for e in r.events if e.task == k and e.kind == kind)
            )
    m.never.set_value(0)


def violated_constraints(model: Any, tol: float = 1e-6) -> list[str]:
    """Names of the constraints the current variable values break (for tests and debugging)."""
    import pyomo.environ as pyo

    bad = []
    for con in model.component_data_objects(pyo.Constraint, active=True):
        body = pyo.value(con.body)
        if (con.has_lb() and body < pyo.value(con.lower) - tol) or (
            con.has_ub() and body > pyo.value(con.upper) + tol
        ):
            bad.append(con.name)
    return bad


def extract_schedule(builder: _Builder) -> Schedule:
    """Read the solved y / lift / b / release values into a PROBLEM.md schedule."""
    d, m = builder.data, builder.m
    moves: dict[tuple[str, Cell, int], Cell] = {}
    for key in builder.y_keys:
        if _on(m.y[key]):
            c, c2, _s, t = builder.arc_of_key[key]
            moves[(key[0], c, t)] = c2
    routes = []
    for a, net in d.nets.items():
        positions = [net.depot]
        t = 0
        while (a, positions[-1], t) in moves and t < d.horizon:
            positions.append(moves[(a, positions[-1], t)])
            t += 1
        events = [Event(t, "lift", k) for (aa, k, t) in m.lift if aa == a and _on(m.lift[aa, k, t])]
        events += [
            Event(t, "station", k, w) for (aa, k, w, t) in m.b if aa == a and _on(m.b[aa, k, w, t])
        ]
        events += [
            Event(t, "release", k)
            for (aa, k, t) in m.release
            if aa == a and _on(m.release[aa, k, t])
        ]
        order = {"lift": 0, "station": 1, "release": 2}
        events.sort(key=lambda e: (e.t, order[e.kind]))
        tasks = net.tasks if d.fixed else tuple(e.task for e in events if e.kind == "lift")
        routes.append(AGVRoute(a, tuple(tasks), positions, events))
    return Schedule(d.instance.name, routes, None, {"formulation": "paper"})


# ----- the plug-in entry point -------------------------------------------------------------------
def build(
    instance: Instance,
    scenario: Scenario | None,
    horizon: int,
    *,
    deadlines: dict[str, int] | None = None,
    prune: str = "auto",
    strengthen: bool = False,
    scenarios: Iterable[Scenario] | None = None,
    **options: Any,
) -> BuiltModel:
    """The corrected paper model of one scenario (or assignment free with ``scenario=None``).

    Args:
        instance: the warehouse, AGVs, tasks and parameters.
        scenario: the fixed assignment and sequence (``r`` and ``S`` fixed), or None (free).
        horizon: the last second ``T`` of the time grid.
        deadlines: optional latest finish per AGV (``<= horizon``).
        prune: drop arcs no valid route can use. ``"sequence"`` (fixed mode): windows per phase
            of the task sequence (earliest arrival after the previous service, latest time that
            still reaches the next one); ``"depot"``: distances from the depot and to the end
            only; ``"none"``: the paper's full space-time network up to the deadlines;
            ``"auto"``: ``"sequence"`` with a scenario, else ``"depot"``; ``"sequences"``
            (free mode): per AGV the union of the ``"sequence"`` networks of every task sequence
            it has in some scenario of ``scenarios`` that fits the deadlines (models/paper.md,
            "A leaner free model").
        strengthen: add valid inequalities that tighten the LP relaxation (not in the paper;
            same integer solutions, faster proofs).
        scenarios: free mode with ``prune="sequences"``: the scenarios the schedules that matter
            serve (None: every scenario of the instance).
        options: ignored (other formulations' options).
    """
    data = PaperData(instance, scenario, horizon, deadlines, prune, scenarios)
    builder = _Builder(data)
    builder.variables()
    builder.assignment()
    builder.routing()
    builder.services()
    builder.movement_rule()
    builder.conflicts()
    if strengthen:
        builder.valid_inequalities()
    finish, energy = builder.expressions()
    stats = {
        "arcs": len(builder.y_keys),
        "mode": "fixed" if data.fixed else "free",
        "prune": data.prune,
        "strengthen": strengthen,
    }
    return BuiltModel(
        model=builder.m,
        finish=finish,
        energy=energy,
        extract=lambda: extract_schedule(builder),
        horizon=horizon,
        load=lambda schedule: encode_schedule(builder, schedule),
        deadlines={a: n.deadline for a, n in data.nets.items()},
        formulation="paper",
        stats=stats,
    )
