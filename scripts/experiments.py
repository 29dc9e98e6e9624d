"""The paper's Section 5 as one protocol: run it (locally or on Dask), report on its files.

    .venv/bin/python scripts/experiments.py run --protocol reduced [--workers 2]
    .venv/bin/python scripts/experiments.py run --protocol paper --scheduler tcp://host:8786
    .venv/bin/python scripts/experiments.py report [--check]

Everything is in :mod:`matec.experiments` (docs/experiments.md).
"""

from __future__ import annotations

import sys

from matec.experiments.command import main

if __name__ == "__main__":
    sys.exit(main())
