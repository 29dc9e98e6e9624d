"""The conflict-based search's layered low level, compiled (numba).

The low level (:func:`matec.search.cbs._plans`) holds per local state of one AGV the least
energy of being there at second ``t`` (a layer) and derives layer ``t + 1`` from it: each
state's least ``energy[pred] + arc energy`` over its predecessors. A state has up to five
predecessors and an AGV's automaton a few hundred to a few thousand states; a search plans
thousands of paths of about a hundred seconds each. In numpy each second was a handful of
calls of a few microseconds each, most of it the calls' own overhead; here a plan's layers
are one call (:func:`advance`) and its path another (:func:`backtrack`).

Layers are the rows of one ``(seconds, states + 1)`` int64 array; the last column is a dummy
state, unreachable, that pads the predecessor table (``pred``/``pred_energy``: slot-major
``(slots, states)``). The constraints of one plan come per second in compressed rows: the
entries of second ``t`` are ``values[ptr[t]:ptr[t + 1]]`` — the states a vertex constraint
bans at ``t``, and the flat slots ``slot * states + state`` of the arcs a move constraint
bans from ``t`` to ``t + 1``.
"""

from __future__ import annotations

import numpy as np

from matec.search.jit import compiled

#: energy of an unreachable state in the layered low level
UNREACHED = 1 << 62
#: how :func:`advance` ended: a finished state reached; past the last constrained second (the
#: completions are exact from here); no path (nothing reached, or the finish bound passed)
DONE, BEYOND, NO_PATH = 0, 1, 2


@compiled
def layer_step(
    energy: np.ndarray,
    pred: np.ndarray,
    pred_energy: np.ndarray,
    banned_slots: np.ndarray,
    cap: int,
    out: np.ndarray,
) -> bool:
    """Write into ``out`` the least energy of each state one second after ``energy``.

    ``banned_slots``: the flat slots of the arcs a move constraint forbids this second (a few
    at most); a state whose least energy exceeds ``cap`` is unreached. Returns whether any
    state is reached."""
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


@compiled
def advance(
    layers: np.ndarray,
    t: int,
    known: int,
    check_finals: bool,
    pred: np.ndarray,
    pred_energy: np.ndarray,
    rules: np.ndarray,
    finals: np.ndarray,
    final_free_from: np.ndarray,
    least_final: bool,
    vertex_ptr: np.ndarray,
    vertex_states: np.ndarray,
    edge_ptr: np.ndarray,
    edge_slots: np.ndarray,
    off_states: np.ndarray,
    off_from: np.ndarray,
) -> tuple[int, int, int]:
    """Fill the layers after second ``t`` until a finished state is reached, the last
    constrained second is passed, or no path is left: ``(outcome, second, finished state)``.

    ``layers``: rows up to ``t`` filled (rows before ``known`` are given, as from an earlier
    plan, and not recomputed), at least ``last + 2`` rows; ``check_finals``: whether the
    finished states at ``t`` itself count (false when resuming after one); ``rules``: the
    energy cap (``UNREACHED``: none), the last constrained second, ``finish_after`` and
    ``finish_by`` (``UNREACHED``: none); ``finals``: the finished states, ``final_free_from``
    the first second each may stay parked from (no constraint on its cell later);
    ``least_final``: of the finished states at one second the least energy one, else the
    first; ``off_states``/``off_from``: the states an ``off_from`` constraint bans from a
    second on."""
    cap, last, finish_after, finish_by = rules[0], rules[1], rules[2], rules[3]
    while True:
        if t > last:
            return BEYOND, t, -1
        if check_finals and t > finish_after:
            done = -1
            for i in range(len(finals)):
                f = finals[i]
                energy = layers[t, f]
                if energy >= UNREACHED or energy > cap or final_free_from[i] > t:
                    continue
                if done < 0 or energy < layers[t, done]:
                    done = f
                if not least_final:
                    break
            if done >= 0:
                return DONE, t, done
        check_finals = True
        if t >= finish_by:
            return NO_PATH, t, -1
        if t + 1 < known:
            t += 1
            continue
        banned = edge_slots[edge_ptr[t] : edge_ptr[t + 1]]
        reached = layer_step(layers[t], pred, pred_energy, banned, cap, layers[t + 1])
        t += 1
        banned_any = False
        for s in vertex_states[vertex_ptr[t] : vertex_ptr[t + 1]]:
            layers[t, s] = UNREACHED
            banned_any = True
        for i in range(len(off_states)):
            if t >= off_from[i]:
                layers[t, off_states[i]] = UNREACHED
                banned_any = True
        if reached and banned_any:  # were the states banned now the only ones reached?
            reached = (layers[t, :-1] < UNREACHED).any()
        if not reached:
            return NO_PATH, t, -1


@compiled
def backtrack(
    layers: np.ndarray,
    t: int,
    end: int,
    pred: np.ndarray,
    pred_energy: np.ndarray,
    edge_ptr: np.ndarray,
    edge_slots: np.ndarray,
    path: np.ndarray,
) -> bool:
    """Write into ``path[: t + 1]`` the states of a least-energy path into ``end`` at second
    ``t``: backwards, each state's first predecessor whose energy plus the arc's gives its
    own (an arc a move constraint forbids skipped). False when no such predecessor exists
    (the layers were not those of this table)."""
    slots, states = pred.shape
    s = end
    path[t] = s
    for second in range(t, 0, -1):
        here = layers[second, s]
        banned = edge_slots[edge_ptr[second - 1] : edge_ptr[second]]
        found = -1
        for k in range(slots):
            p = pred[k, s]
            if p == states or k * states + s in banned:
                continue
            if layers[second - 1, p] + pred_energy[k, s] == here:
                found = p
                break
        if found < 0:
            return False
        s = found
        path[second - 1] = s
    return True


@compiled
def best_completion(energy: np.ndarray, to_go: np.ndarray, now: int) -> tuple[int, int]:
    """The least ``now + energy[s] + to_go[s]`` over the states reached that can finish
    (``to_go[s] >= 0``), the least state on ties: ``(total, state)``; ``(-1, -1)`` when none."""
    best, state = -1, -1
    for s in range(len(to_go)):
        if energy[s] < UNREACHED and to_go[s] >= 0:
            total = now + energy[s] + to_go[s]
            if state < 0 or total < best:
                best, state = total, s
    return best, state
