"""How values are shown: safe names, integral numbers, counted nouns."""

from __future__ import annotations

from matec.display import count, number, safe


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
