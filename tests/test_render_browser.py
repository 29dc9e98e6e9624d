"""The HTML replay in a real browser: headless Chromium loads it, jumps to a second, screenshots it.

Skips with a reason when no Chromium is installed (Debian: ``apt-get install chromium``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from matec.instance import Instance
from matec.render import agv_colour, loaded_flags
from matec.replay import HTML_CELL, HTML_ORIGIN, schedule_html
from matec.schedule import Schedule
from test_render import REFERENCE_PLAN, staggered_schedule

CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium is not installed (apt-get install chromium)"
)
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-logging=stderr",
    "--v=0",
)


def chromium(*args: str) -> subprocess.CompletedProcess[str]:
    """Run headless Chromium once with a fresh empty profile."""
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run(
            [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
            capture_output=True,
            text=True,
            timeout=90,
            check=False,
            env={**os.environ, "HOME": profile},
        )


def console_errors(stderr: str) -> list[str]:
    """Uncaught script errors reported on Chromium's console log."""
    return [line for line in stderr.splitlines() if "CONSOLE" in line and "Uncaught" in line]


class _Tags(HTMLParser):
    """Collects the attributes of every element, by tag."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))


def dom_after_load(url: str) -> tuple[list[tuple[str, dict[str, str | None]]], str]:
    """The DOM (as tag attributes) after the page's scripts ran, and Chromium's stderr."""
    run = chromium("--virtual-time-budget=2000", "--dump-dom", url)
    assert run.returncode == 0, run.stderr[-2000:]
    parser = _Tags()
    parser.feed(run.stdout)
    return parser.tags, run.stderr


def agv_state(tags: list[tuple[str, dict[str, str | None]]]) -> dict[str, dict[str, float | str]]:
    """Per AGV: the cell the page claims and the circle's pixel centre."""
    state: dict[str, dict[str, float | str]] = {}
    current = None
    for tag, attrs in tags:
        if tag == "g" and "agv" in (attrs.get("class") or "").split():
            current = attrs["data-agv"]
            state[current] = {
                "x": attrs["data-x"],
                "y": attrs["data-y"],
                "loaded": attrs["data-loaded"],
                "class": attrs["class"],
            }
        elif tag == "circle" and current is not None:
            state[current].update(cx=float(attrs["cx"]), cy=float(attrs["cy"]))
            current = None
    return state


def centre(cell: tuple[int, int]) -> tuple[float, float]:
    """Pixel centre of a cell in the replay's SVG."""
    return (HTML_ORIGIN + (cell[0] + 0.5) * HTML_CELL, HTML_ORIGIN + (cell[1] + 0.5) * HTML_CELL)


@pytest.fixture(scope="module")
def replay(reference: Instance, tmp_path_factory: pytest.TempPathFactory) -> tuple[Schedule, Path]:
    """A valid schedule of the 10x10 case and its replay page on disk."""
    schedule = staggered_schedule(reference, REFERENCE_PLAN)
    page = tmp_path_factory.mktemp("replay") / "replay.html"
    page.write_text(schedule_html(schedule, reference), encoding="utf-8")
    return schedule, page


def busy_second(schedule: Schedule, instance: Instance) -> int:
    """A second at which every AGV is on its way and at least one carries a pod."""
    horizon = min(r.finish for r in schedule.agvs)
    for t in range(1, horizon):
        cells = {r.positions[t] for r in schedule.agvs}
        starts = {instance.agv(r.id).start for r in schedule.agvs}
        if not cells & starts and any(loaded_flags(r, instance)[t] for r in schedule.agvs):
            return t
    raise AssertionError("no second with all AGVs away from their depots")


@pytest.mark.parametrize("how", ["hash", "query", "function"])
def test_page_shows_the_agvs_where_the_schedule_says(
    reference: Instance, replay, how: str, tmp_path: Path
) -> None:
    """At the requested second every AGV's cell, circle centre and load status match the schedule.

    The second is requested three ways: ``#t=N``, ``?t=N``, and ``window.matecShow(N)`` called by a
    script appended to the page.
    """
    schedule, page = replay
    t = busy_second(schedule, reference)
    if how == "function":
        scripted = tmp_path / "scripted.html"
        scripted.write_text(
            page.read_text().replace("</body>", f"<script>window.matecShow({t});</script></body>"),
            encoding="utf-8",
        )
        url = scripted.as_uri()
    else:
        url = page.as_uri() + ("#" if how == "hash" else "?") + f"t={t}"
    tags, stderr = dom_after_load(url)
    attrs = {tag: a for tag, a in tags if tag in ("body", "html", "svg")}
    assert attrs["body"].get("data-matec-ready") == "1"
    assert "data-matec-error" not in attrs["html"] and console_errors(stderr) == []
    assert attrs["svg"]["data-t"] == str(t)
    state = agv_state(tags)
    assert sorted(state) == sorted(r.id for r in schedule.agvs)
    for route in schedule.agvs:
        cell = route.positions[t]
        got = state[route.id]
        assert (int(got["x"]), int(got["y"])) == cell
        assert (got["cx"], got["cy"]) == pytest.approx(centre(cell), abs=0.06)
        loaded = loaded_flags(route, reference)[t]
        assert got["loaded"] == ("1" if loaded else "0")
        assert ("loaded" in str(got["class"]).split()) == loaded


def test_after_the_horizon_agvs_stay_at_their_last_cell(reference: Instance, replay) -> None:
    """A second past the end is clamped to the horizon; every AGV is back at its depot."""
    schedule, page = replay
    tags, _ = dom_after_load(page.as_uri() + "#t=100000")
    state = agv_state(tags)
    horizon = max(r.finish for r in schedule.agvs)
    assert {tag: a for tag, a in tags}["svg"]["data-t"] == str(horizon)
    for route in schedule.agvs:
        start = reference.agv(route.id).start
        assert (int(state[route.id]["x"]), int(state[route.id]["y"])) == start
        assert state[route.id]["loaded"] == "0"


def colour_near(
    image: np.ndarray,
    point: tuple[float, float],
    colour: str,
    radius: int = 10,
    tolerance: int = 30,
) -> int:
    """Pixels of ``colour`` (hex) within a square of ``radius`` around a pixel position."""
    x, y = int(round(point[0])), int(round(point[1]))
    patch = image[max(0, y - radius) : y + radius + 1, max(0, x - radius) : x + radius + 1, :3]
    rgb = np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(patch.astype(int) - rgb).max(axis=2) <= tolerance).sum())


def test_screenshot_shows_each_agv_at_its_cell(reference: Instance, replay, tmp_path: Path) -> None:
    """A headless screenshot at second t shows every AGV's colour at its scheduled cell.

    The same colour is absent where the AGV was at second 0 (its depot shows only a thin frame),
    so the check would fail if the page ignored the requested second.
    """
    schedule, page = replay
    t = busy_second(schedule, reference)
    shot = tmp_path / "frame.png"
    run = chromium(
        "--force-device-scale-factor=1",
        "--window-size=800,700",
        "--hide-scrollbars",
        "--virtual-time-budget=2000",
        f"--screenshot={shot}",
        page.as_uri() + f"#t={t}",
    )
    assert run.returncode == 0 and shot.stat().st_size > 1000, run.stderr[-2000:]
    image = np.asarray(Image.open(shot).convert("RGB"))
    assert image.shape[:2] == (700, 800)
    for i, agv in enumerate(reference.agvs):
        route = schedule.route(agv.id)
        here = colour_near(image, centre(route.positions[t]), agv_colour(i))
        there = colour_near(image, centre(agv.start), agv_colour(i), radius=6)
        assert here > 80, (agv.id, here)
        assert there < 10, (agv.id, there)
    Image.open(shot).save(tmp_path / "kept.png")  # a readable PNG, not just bytes


class _Text(HTMLParser):
    """Collects the text inside the element with a given id."""

    def __init__(self, ident: str) -> None:
        super().__init__()
        self.ident, self.depth, self.text = ident, 0, []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if self.depth or dict(attrs).get("id") == self.ident:
            self.depth += 1

    def handle_endtag(self, tag: str) -> None:
        if self.depth:
            self.depth -= 1

    def handle_data(self, data: str) -> None:
        if self.depth:
            self.text.append(data)


@pytest.mark.solver
def test_replay_of_the_swap_demo_names_the_conflict_at_its_second(tmp_path: Path) -> None:
    """The MILP without its swap constraint: at the conflict second the page lists the swap,
    and the two AGVs stand in each other's cell one second later."""
    from matec.instance import load_instance
    from matec.scenario import Scenario
    from test_validate import load_swap_demo

    demo = load_swap_demo()
    instance = load_instance(demo.INSTANCE)
    cut = demo.solve_without(instance, Scenario.from_key(instance, demo.SCENARIO), ["swap"])
    (violation,) = cut.report.violations
    page = tmp_path / "swap.html"
    page.write_text(schedule_html(cut.schedule, instance), encoding="utf-8")
    texts = {}
    for t in (violation.t, violation.t + 1):
        run = chromium("--virtual-time-budget=2000", "--dump-dom", page.as_uri() + f"#t={t}")
        listing = _Text("violations")
        listing.feed(run.stdout)
        texts[t] = "".join(listing.text)
        tags = _Tags()
        tags.feed(run.stdout)
        state = agv_state(tags.tags)
        for route in cut.schedule.agvs:
            assert (int(state[route.id]["x"]), int(state[route.id]["y"])) == route.positions[t]
    assert "swap_conflict" in texts[violation.t] and "A1 and A2 swap" in texts[violation.t]
    assert texts[violation.t + 1] == ""


def test_markup_in_names_does_not_break_the_replay(reference: Instance, tmp_path: Path) -> None:
    """A name and task lists containing '<!--<script>' and '</script>': the page still runs."""
    from dataclasses import replace

    markup = "<!--<script>x</script><!--<script>"
    schedule = staggered_schedule(reference, REFERENCE_PLAN)
    schedule = Schedule(markup, [replace(r, tasks=(*r.tasks, markup)) for r in schedule.agvs])
    page = tmp_path / "odd.html"
    page.write_text(schedule_html(schedule, replace(reference, name=markup)), encoding="utf-8")
    tags, stderr = dom_after_load(page.as_uri() + "#t=3")
    attrs = {tag: a for tag, a in tags if tag in ("body", "html", "svg")}
    assert attrs["body"].get("data-matec-ready") == "1"
    assert "data-matec-error" not in attrs["html"] and console_errors(stderr) == []
    assert attrs["svg"]["data-t"] == "3"
