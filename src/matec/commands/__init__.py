"""One module per ``matec`` subcommand.

Each module defines ``register(subparsers) -> None``, which adds its parser and sets
``func=run`` (a callable ``(args) -> int``). Modules keep heavy imports (Pyomo, OR-Tools) inside
``run`` so that ``matec --help`` stays fast. The CLI discovers the modules listed in
:data:`COMMAND_MODULES`.
"""

COMMAND_MODULES = (
    "instance",
    "schedule",
    "relax",
    "bound",
    "milp",
    "solve",
    "plan",
    "heuristic",
    "validate",
    "render",
)
