"""The compiled second of the low level against numpy written out: the least energy per state
over its predecessors, banned arcs skipped, states above the cap unreached."""

from __future__ import annotations

import numpy as np
import pytest

from matec.search.layer_step import UNREACHED, layer_step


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
