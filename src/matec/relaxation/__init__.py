"""The MDTSP relaxation: collision-free lower bounds and the scenario enumerator.

``bounds``      the bound of one scenario (``scenario_bound``), both energy models
``enumerate``   all scenarios (CP-SAT or direct) and the numpy bounds table (``scenario_table``)
``vectorised``  the numpy evaluation behind the table (permutation x composition blocks)
``routing``     OR-Tools multi-depot routing for one scalarisation, for instances too large to
                enumerate

See docs/relaxation.md.
"""
