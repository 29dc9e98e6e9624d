"""matec's errors survive the trip through a worker process (pickling) with their fields."""

from __future__ import annotations

import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor

import pytest

from matec.errors import MatecInputError


def _refuse(field: str) -> None:
    raise MatecInputError(field, "must be positive")


def test_input_error_pickles_with_its_field_and_reason():
    error = pickle.loads(pickle.dumps(MatecInputError("parameters.speed", "must be positive")))
    assert type(error) is MatecInputError
    assert (error.field, error.reason) == ("parameters.speed", "must be positive")
    assert str(error) == "parameters.speed: must be positive"


def test_input_error_raised_in_a_worker_reaches_the_parent_intact():
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        future = pool.submit(_refuse, "tasks[3].pod")
        with pytest.raises(MatecInputError) as caught:
            future.result(timeout=120)
    assert caught.value.field == "tasks[3].pod"
    assert str(caught.value) == "tasks[3].pod: must be positive"
