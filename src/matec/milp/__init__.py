"""The MATEC MILPs: formulations (``staged``, ``paper``) and the solve layer.

``matec.milp.formulation`` defines the plug-in interface (:class:`BuiltModel`,
:class:`SolverSettings`,
:class:`MilpResult`); ``matec.milp.solve`` solves one scenario (:func:`solve_scenario`) or its exact
non-dominated set (:func:`solve_scenario_front`). Pyomo is imported only by the builders and solve.
"""

from matec.milp.formulation import BuiltModel, MilpResult, SolverSettings

__all__ = ["BuiltModel", "MilpResult", "SolverSettings"]
