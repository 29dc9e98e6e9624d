"""The paper's nine sets: names parsed once for every script, files found in instances/."""

from __future__ import annotations

import pytest

from conftest import ROOT
from matec.errors import MatecInputError
from matec.paper_sets import PAPER_SETS, load_paper_set, parse_paper_sets


def test_nine_sets_in_the_papers_order() -> None:
    assert PAPER_SETS[:3] == ("36t-5a", "36t-8a", "36t-10a") and PAPER_SETS[-1] == "100t-10a"
    assert len(set(PAPER_SETS)) == 9


def test_names_are_parsed_and_an_unknown_one_names_the_option() -> None:
    assert parse_paper_sets(" 72t-10a, ,36t-5a ") == ["72t-10a", "36t-5a"]
    with pytest.raises(MatecInputError) as error:
        parse_paper_sets("36t-5a,../../etc/passwd", "--sets")
    assert error.value.field == "--sets" and "../../etc/passwd" in str(error.value)


def test_every_set_file_is_shipped_with_its_tasks_and_agvs() -> None:
    for name in PAPER_SETS:
        tasks, agvs = (int(part[:-1]) for part in name.split("-"))
        instance = load_paper_set(ROOT, name)
        assert (len(instance.tasks), len(instance.agvs)) == (tasks, agvs)
    with pytest.raises(ValueError):
        load_paper_set(ROOT, "../paper-21x47-36t-5a")
