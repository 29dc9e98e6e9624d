"""How values are shown: safe names, integral numbers, counted nouns."""

from __future__ import annotations

import math

from matec.display import big_count, count, number, safe


def test_safe_escapes_terminal_controls_and_keeps_text() -> None:
    """Escape sequences, newlines, bidi overrides become visible escapes; letters stay."""
    assert safe("\x1b[31mred\x1b[0m") == "\\x1b[31mred\\x1b[0m"
    assert safe("a\nb\rc\x07") == "a\\x0ab\\x0dc\\x07"
    assert safe("evil\u202etxt") == "evil\\u202etxt"
    assert safe("Lager Süd 北") == "Lager Süd 北"
    assert "\n" not in safe("x\n" * 3)


def test_number_prints_integral_values_as_integers() -> None:
    """2950700.0 is 2950700, 79100.0 is 79100; fractions keep 6 significant digits."""
    assert number(2950700.0) == "2950700"
    assert number(79100.0) == "79100"
    assert number(79100) == "79100"
    assert number(12.5) == "12.5"
    assert number(1 / 3) == "0.333333"
    assert number(float("inf")) == "inf"


def test_count_is_singular_for_one() -> None:
    """1 workstation, 2 workstations, 1,000 tasks."""
    assert count(1, "workstation") == "1 workstation"
    assert count(2, "workstation") == "2 workstations"
    assert count(1000, "task") == "1,000 tasks"
    assert count(0, "AGV") == "0 AGVs"


def test_big_count_beyond_the_largest_float() -> None:
    """Scenario counts of hundreds of tasks exceed 1.8e308 (500 tasks: 1.2e+1134), and of
    thousands the digits str() converts: shown like the floats below (it was an OverflowError
    traceback in every message of the size check)."""
    assert big_count(999_999_999) == "999,999,999"
    assert big_count(19 * 10**45) == "1.9e+46" == f"{19e45:.2g}"
    assert big_count(10**308) == "1e+308"
    assert big_count(2 * 10**308) == "2e+308"
    assert big_count(199 * 10**398) == "2e+400"
    assert big_count(10**400 - 1) == "1e+400"
    assert big_count(math.factorial(500)) == "1.2e+1134"
    assert big_count(math.factorial(10_000)) == "2.8e+35659"
