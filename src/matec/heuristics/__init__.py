"""Heuristic path routing (the paper's Section 4.1-4.2).

- :mod:`matec.heuristics.reservation`  the space-time reservation table of planned routes;
- :mod:`matec.heuristics.astar`        modified space-time A* for one leg, with the in-aisle
  back-out rule (Algorithms 2-3);
- :mod:`matec.heuristics.priority`     priority rules (Algorithm 4) as small plug-ins;
- :mod:`matec.heuristics.planner`      whole task sequences of all AGVs -> a valid schedule.

Entry point: :func:`matec.heuristics.planner.plan`.
"""
