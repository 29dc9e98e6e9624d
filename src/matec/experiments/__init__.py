"""The paper's Section 5 as a protocol: runs, statistics, tables and figures.

``protocol``    what is run: sets, arms (algorithm x variant), seeds, task combinations, budgets;
                the named protocols (smoke, reduced, hour, paper) are defined there and only there
``recording``   an evaluator that records the archive's history, so one run gives the whole
                HV-against-budget curve
``tasks``       one unit of work each (a heuristic run, a batch of priority-rule plans, a bound
                set) and the rows it produces
``runner``      runs the tasks in a local process pool or on a Dask cluster, appending the rows
                to CSV files as they arrive (an interrupted run resumes)
``statistics``  Kruskal-Wallis, pairwise Mann-Whitney with Holm's correction, paired Wilcoxon
``analysis``    the tables, computed from the CSV files only
``figures``     the box plots and budget curves (PNG)
``report``      the generated part of docs/experiments.md, and its check

Command line: ``scripts/experiments.py run|report`` (docs/experiments.md).
"""
