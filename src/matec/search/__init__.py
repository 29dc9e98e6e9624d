"""Exact joint-state search over all AGVs' seconds: the oracle the MILPs are checked against.

- :mod:`matec.search.automaton`  one AGV's route as a finite automaton (canonical dwells);
- :mod:`matec.search.joint`      A* over joint states for G1, G3, G2, labels for G4, proofs of
  infeasibility, the size guard;
- :mod:`matec.search.generate`   small hard instances (corridors, bays, dead ends, ...).

Entry point: :func:`matec.search.joint.search_scenario`.
"""
