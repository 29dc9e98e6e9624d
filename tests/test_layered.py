"""The compiled second of the low level against numpy written out: the least energy per state
over its predecessors, banned arcs skipped, states above the cap unreached."""

from __future__ import annotations

import numpy as np
import pytest

from matec.search.layered import (
    BEYOND,
    DONE,
    NO_PATH,
    UNREACHED,
    advance,
    backtrack,
    best_completion,
    layer_step,
)


def numpy_step(energy, pred, pred_energy, banned_slots, cap):
    """The same second in numpy (the low level's form before it was compiled)."""
    options = energy[pred] + pred_energy
    options.flat[banned_slots] = UNREACHED
    nxt = np.minimum(options.min(axis=0), UNREACHED)
    nxt[nxt > cap] = UNREACHED
    return np.append(nxt, UNREACHED)


@pytest.mark.parametrize("seed", range(12))
def test_a_compiled_second_is_the_numpy_second(seed: int) -> None:
    rng = np.random.default_rng(seed)
    states, slots = int(rng.integers(1, 60)), int(rng.integers(1, 6))
    pred = rng.integers(0, states + 1, size=(slots, states))  # ``states``: the dummy
    pred_energy = rng.integers(0, 50, size=(slots, states))
    energy = rng.integers(0, 200, size=states + 1)
    energy[rng.random(states + 1) < 0.3] = UNREACHED
    energy[states] = UNREACHED
    banned_slots = rng.choice(
        pred.size, size=int(rng.integers(0, min(8, pred.size + 1))), replace=False
    )
    cap = int(rng.integers(50, 300)) if seed % 2 else UNREACHED
    out = np.empty(states + 1, dtype=np.int64)

    reached = layer_step(energy, pred, pred_energy, banned_slots, cap, out)

    expected = numpy_step(energy, pred, pred_energy, banned_slots, cap)
    assert out.tolist() == expected.tolist()
    assert reached == bool((expected < UNREACHED).any())


def test_a_cap_and_a_banned_arc_leave_states_unreached() -> None:
    energy = np.array([0, UNREACHED, UNREACHED])  # state 0 reached, 1 not, 2 the dummy
    from_zero = np.array([[0, 0]])  # both states come from state 0 at energy 7
    arc_energy = np.full((1, 2), 7)
    no_slots = np.zeros(0, dtype=np.int64)
    out = np.empty(3, dtype=np.int64)

    assert layer_step(energy, from_zero, arc_energy, no_slots, UNREACHED, out)
    assert out.tolist() == [7, 7, UNREACHED]
    assert not layer_step(energy, from_zero, arc_energy, no_slots, 6, out)
    assert out.tolist() == [UNREACHED] * 3
    assert layer_step(energy, from_zero, arc_energy, np.array([1]), UNREACHED, out)
    assert out.tolist() == [7, UNREACHED, UNREACHED]
    from_dummy = np.array([[2, 2]])
    assert not layer_step(energy, from_dummy, arc_energy, no_slots, UNREACHED, out)


def python_advance(
    layers,
    pred,
    pred_energy,
    cap,
    last,
    finish_after,
    finish_by,
    finals,
    free_from,
    least_final,
    vertex_at,
    edge_at,
    off,
):
    """:func:`advance` from second 0 written out in Python, on dictionaries of constraints:
    ``vertex_at``/``edge_at``: per second the banned states / flat arc slots; ``off``: per
    state the second it is banned from."""
    t = 0
    while True:
        if t > last:
            return BEYOND, t, -1
        if t > finish_after:
            ok = [
                f
                for f, free in zip(finals, free_from, strict=True)
                if layers[t, f] < UNREACHED and layers[t, f] <= cap and free <= t
            ]
            if ok:
                return DONE, t, min(ok, key=lambda f: layers[t, f]) if least_final else ok[0]
        if t >= finish_by:
            return NO_PATH, t, -1
        nxt = numpy_step(layers[t], pred, pred_energy, np.array(edge_at.get(t, []), int), cap)
        t += 1
        nxt[vertex_at.get(t, [])] = UNREACHED
        nxt[[s for s, t0 in off.items() if t >= t0]] = UNREACHED
        layers[t] = nxt
        if not (nxt < UNREACHED).any():
            return NO_PATH, t, -1


def by_second(entries: dict[int, list[int]], seconds: int):
    """Compressed rows of per-second lists."""
    ptr = np.zeros(seconds + 1, dtype=np.int64)
    values = []
    for t in range(seconds):
        values += entries.get(t, [])
        ptr[t + 1] = len(values)
    return ptr, np.array(values, dtype=np.int64)


@pytest.mark.parametrize("seed", range(40))
def test_compiled_layers_and_path_are_the_python_ones(seed: int) -> None:
    """Random tables and constraints: the same outcome, second, state and layers as the
    Python loop, and the backtracked path uses only allowed arcs whose energies add up."""
    rng = np.random.default_rng(seed)
    states, slots = int(rng.integers(3, 30)), int(rng.integers(1, 5))
    pred = rng.integers(0, states + 1, size=(slots, states))
    pred[0] = rng.integers(0, states, size=states)  # every state has one real predecessor
    pred_energy = rng.integers(0, 9, size=(slots, states))
    last = int(rng.integers(0, 25))
    seconds = last + 3
    vertex_at = {
        int(t): rng.choice(states, size=2).tolist() for t in rng.integers(1, last + 2, size=3)
    }
    edge_at = {int(t): rng.choice(pred.size, size=2).tolist() for t in rng.integers(0, last + 1, 3)}
    off = {int(s): int(rng.integers(0, last + 2)) for s in rng.choice(states, size=2)}
    finals = np.array(sorted(rng.choice(states, size=3, replace=False)), dtype=np.int64)
    free_from = rng.integers(0, last + 2, size=3)
    cap = int(rng.integers(5, 80)) if seed % 2 else UNREACHED
    finish_after = int(rng.integers(-1, 4))
    finish_by = int(rng.integers(0, last + 2)) if seed % 3 == 0 else UNREACHED
    least_final = bool(seed % 4 < 2)
    start = np.full(states + 1, UNREACHED, dtype=np.int64)
    start[0] = 0

    expected_layers = np.full((seconds, states + 1), -1, dtype=np.int64)
    expected_layers[0] = start
    expected = python_advance(
        expected_layers, pred, pred_energy, cap, last, finish_after, finish_by, finals,
        free_from, least_final, vertex_at, edge_at, off,
    )  # fmt: skip
    layers = np.full((seconds, states + 1), -1, dtype=np.int64)
    layers[0] = start
    off_states = np.array(list(off), dtype=np.int64)
    rules = np.array([cap, last, finish_after, finish_by], dtype=np.int64)
    edge = by_second(edge_at, seconds)
    got = advance(
        layers,
        0,
        1,
        True,
        pred,
        pred_energy,
        rules,
        finals,
        free_from,
        least_final,
        *by_second(vertex_at, seconds),
        *edge,
        off_states,
        np.array(list(off.values()), dtype=np.int64),
    )

    assert got == expected
    t = got[1]
    assert layers[: t + 1].tolist() == expected_layers[: t + 1].tolist()
    if got[0] != DONE:
        return
    path = np.empty(t + 1, dtype=np.int64)
    assert backtrack(layers, t, got[2], pred, pred_energy, *edge, path)
    assert path[0] == 0 and path[t] == got[2]
    for second in range(t):
        arcs = [
            k
            for k in range(slots)
            if pred[k, path[second + 1]] == path[second]
            and k * states + path[second + 1] not in edge_at.get(second, [])
        ]
        assert any(
            layers[second, path[second]] + pred_energy[k, path[second + 1]]
            == layers[second + 1, path[second + 1]]
            for k in arcs
        )


def test_a_second_known_from_an_earlier_plan_is_not_recomputed() -> None:
    """Rows before ``known`` are taken as given (a parent's layers), the rest computed."""
    pred = np.array([[0, 0]])  # both states come from state 0
    pred_energy = np.array([[1, 1]])
    layers = np.full((4, 3), UNREACHED, dtype=np.int64)
    layers[0, 0] = layers[1, 0] = 0  # a given second 1 where state 0 stayed at energy 0
    rules = np.array([UNREACHED, 2, -1, UNREACHED], dtype=np.int64)
    nothing = (np.zeros(5, dtype=np.int64), np.zeros(0, dtype=np.int64))
    no_off = np.zeros(0, dtype=np.int64)
    outcome = advance(
        layers,
        0,
        2,
        True,
        pred,
        pred_energy,
        rules,
        np.array([1]),
        np.array([0]),
        False,
        *nothing,
        *nothing,
        no_off,
        no_off,
    )
    assert outcome == (DONE, 2, 1)
    assert layers[:3, :2].tolist() == [[0, UNREACHED], [0, UNREACHED], [1, 1]]


@pytest.mark.parametrize("seed", range(10))
def test_the_best_completion_is_numpys_argmin(seed: int) -> None:
    """The least total over the states reached that can finish, the least state on ties."""
    rng = np.random.default_rng(seed)
    states = int(rng.integers(1, 40))
    energy = rng.integers(0, 6, size=states + 1)
    energy[rng.random(states + 1) < 0.3] = UNREACHED
    to_go = rng.integers(-1, 4, size=states)
    reach = np.flatnonzero((energy[:states] < UNREACHED) & (to_go >= 0))
    got = best_completion(energy, to_go, 100)
    if len(reach) == 0:
        assert got == (-1, -1)
        return
    totals = 100 + energy[reach] + to_go[reach]
    k = int(np.argmin(totals))
    assert got == (int(totals[k]), int(reach[k]))
