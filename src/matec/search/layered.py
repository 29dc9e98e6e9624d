"""One second of the conflict-based search's layered low level, compiled (numba).

The low level (:func:`matec.search.cbs._plans`) holds per local state the least energy of
being there at second ``t`` and derives second ``t + 1`` from it: each state's least
``energy[pred] + arc energy`` over its predecessors. A state has up to five predecessors and
an AGV's automaton a few hundred to a few thousand states, so in numpy each second was a
handful of calls of a few microseconds each, most of it the calls' own overhead; a search
takes hundreds of thousands of seconds. Compiled, a second is one call.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

#: energy of an unreachable state in the layered low level
UNREACHED = 1 << 62


def _compiled(function: Callable) -> Callable:
    """``function`` compiled, its machine code cached beside this module like the bytecode
    (compiled anew in each process where no cache folder is writable)."""
    try:
        return njit(cache=True, nogil=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return njit(nogil=True)(function)


@_compiled
def layer_step(
    energy: np.ndarray,
    pred: np.ndarray,
    pred_energy: np.ndarray,
    banned_slots: np.ndarray,
    cap: int,
    out: np.ndarray,
) -> bool:
    """Write into ``out`` the least energy of each state one second after ``energy``.

    ``energy``: per state (and a last, dummy state, unreachable) the least energy so far,
    ``UNREACHED`` where the state is not reached; ``pred``/``pred_energy``: slot-major
    ``(slots, states)`` predecessor states (the dummy where a state has fewer) and arc
    energies; ``banned_slots``: flat indices ``slot * states + state`` of arcs a move
    constraint forbids this second (a few at most); a state whose least energy exceeds
    ``cap`` is unreached. Returns whether any state is reached."""
    slots, states = pred.shape
    for s in range(states):  # slot by slot: each pass reads its rows in order
        out[s] = energy[pred[0, s]] + pred_energy[0, s]
    for k in range(1, slots):
        for s in range(states):
            value = energy[pred[k, s]] + pred_energy[k, s]
            if value < out[s]:
                out[s] = value
    for banned in banned_slots:  # a state with a banned arc: the least over its other arcs
        s = banned % states
        best = UNREACHED
        for k in range(slots):
            if k * states + s not in banned_slots:
                best = min(best, energy[pred[k, s]] + pred_energy[k, s])
        out[s] = best
    reached = False
    for s in range(states):
        if out[s] >= UNREACHED or out[s] > cap:
            out[s] = UNREACHED
        else:
            reached = True
    out[states] = UNREACHED
    return reached
