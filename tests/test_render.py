"""PNG pictures and the HTML replay (without a browser; see test_render_browser.py for that)."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from conftest import straight_route
from matec.cli import main
from matec.errors import ExitCode
from matec.instance import Instance
from matec.render import (
    agv_colour,
    draw_fronts,
    draw_instance,
    draw_schedule,
    loaded_flags,
    phase_labels,
)
from matec.replay import schedule_html
from matec.schedule import Schedule, save_schedule
from matec.validator import validate_schedule

REFERENCE_PLAN = {"A1": ("K1", "K2"), "A2": ("K3",), "A3": ("K4", "K5")}


def staggered_schedule(instance: Instance, plan: dict[str, tuple[str, ...]]) -> Schedule:
    """A valid schedule from shortest-path routes: each AGV waits at its depot until it is clear.

    The AGVs are added one by one with the smallest depot delay that keeps the partial schedule free
    of conflicts; the result is checked by the validator.
    """
    routes = []
    for agv_id, tasks in plan.items():
        for delay in range(300):
            route = straight_route(instance, agv_id, tasks, delay=delay)
            report = validate_schedule(Schedule(instance.name, [*routes, route]), instance)
            if not report.kinds() - {"agv_count", "task_count"}:
                routes.append(route)
                break
        else:
            raise AssertionError(f"no delay makes {agv_id}'s route conflict-free")
    schedule = Schedule(instance.name, routes)
    report = validate_schedule(schedule, instance)
    assert report.ok, report.summary()
    return schedule.with_objectives(instance)


@pytest.fixture(scope="module")
def reference_schedule(reference: Instance) -> Schedule:
    """A valid three-AGV schedule of the paper's 10x10 case."""
    return staggered_schedule(reference, REFERENCE_PLAN)


def colour_pixels(image: np.ndarray, colour: str, tolerance: float = 0.12) -> int:
    """How many pixels of an RGB(A) float image are within ``tolerance`` of a hex colour."""
    rgb = np.array([int(colour[i : i + 2], 16) / 255 for i in (1, 3, 5)])
    return int((np.abs(image[..., :3] - rgb).max(axis=2) < tolerance).sum())


def test_loaded_flags_reproduce_the_validators_energy(
    reference: Instance, reference_schedule: Schedule
) -> None:
    """500 J per loaded second and 200 J per empty second, summed over the flags, is the energy."""
    report = validate_schedule(reference_schedule, reference)
    p = reference.parameters
    for route in reference_schedule.agvs:
        flags = loaded_flags(route, reference)[: route.finish]
        energy = sum(p.energy_loaded if f else p.energy_unloaded for f in flags)
        assert energy == report.agv_energies[route.id]
        lift = next(e for e in route.events if e.kind == "lift")
        assert not flags[lift.t + p.lift_time - 1] and flags[lift.t + p.lift_time]


def test_phase_labels_follow_the_events(reference: Instance, reference_schedule: Schedule) -> None:
    """Each dwell second is labelled with its service, moves with the leg's goal, the end 'done'."""
    route = reference_schedule.route("A1")
    labels = phase_labels(route, reference)
    assert len(labels) == route.finish + 1
    lift, station, release = route.events[:3]
    assert labels[lift.t] == labels[lift.t + 2] == "lifting K1"
    assert labels[lift.t - 1] == "to pod of K1"
    assert labels[station.t] == f"picking K1 at {station.station}"
    assert labels[station.t - 1] == f"to {station.station} with K1"
    assert labels[release.t - 1] == "back to pod with K1"
    assert labels[route.finish - 1] == "to depot" and labels[-1] == "done"


def test_draw_instance_shows_the_cell_kinds(reference: Instance, tmp_path: Path) -> None:
    """The PNG exists and contains workstation, task-pod and depot colours."""
    path = draw_instance(reference, tmp_path / "warehouse.png")
    image = imread(path)
    assert image.shape[0] > 200 and image.shape[1] > 200
    assert colour_pixels(image, "#9ecae1") > 100  # workstations
    assert colour_pixels(image, "#c9a227") > 100  # the task pods
    assert colour_pixels(image, agv_colour(0)) > 20  # A1's depot frame


def test_draw_schedule_draws_every_route(
    reference: Instance, reference_schedule: Schedule, tmp_path: Path
) -> None:
    """Each AGV's colour covers far more pixels with its route drawn than on the bare warehouse."""
    bare = imread(draw_instance(reference, tmp_path / "bare.png"))
    routes = imread(draw_schedule(reference_schedule, reference, tmp_path / "routes.png"))
    for i, _ in enumerate(reference.agvs):
        bare_count = colour_pixels(bare, agv_colour(i)) / bare.shape[0] / bare.shape[1]
        route_count = colour_pixels(routes, agv_colour(i)) / routes.shape[0] / routes.shape[1]
        assert route_count > 3 * bare_count


def test_draw_schedule_draws_an_invalid_schedule_too(reference: Instance, tmp_path: Path) -> None:
    """Conflicting routes (all AGVs leave at once) are drawn; the picture is not a verdict."""
    schedule = Schedule(
        reference.name, [straight_route(reference, a, ts) for a, ts in REFERENCE_PLAN.items()]
    )
    assert not validate_schedule(schedule, reference).ok
    assert imread(draw_schedule(schedule, reference, tmp_path / "bad.png")).size > 0


def test_the_picture_title_shows_recomputed_objectives(
    reference: Instance, reference_schedule: Schedule, tmp_path: Path, monkeypatch
) -> None:
    """A file stating G1 = 1 is titled with the G1 its routes give, and INVALID (the title
    showed the stated values)."""
    from dataclasses import replace

    from matplotlib.axes import Axes

    titles: list[str] = []
    monkeypatch.setattr(Axes, "set_title", lambda self, text, **kw: titles.append(text))
    real = reference_schedule.values()
    lying = reference_schedule.with_values(replace(real, G1=1.0))
    draw_schedule(lying, reference, tmp_path / "lying.png")
    draw_schedule(reference_schedule, reference, tmp_path / "true.png")
    assert f"G1={real.G1:g} " in titles[0] and "G1=1 " not in titles[0]
    assert titles[0].endswith("INVALID") and not titles[1].endswith("INVALID")


def test_draw_fronts_overlays_every_front(tmp_path: Path) -> None:
    """Both fronts appear in the picture; one objective alone cannot be drawn as pairs."""
    exact = np.array([[1, 4, 2, 3], [2, 3, 1, 4]])
    heuristic = np.array([[1.5, 4, 2, 3], [3, 3, 3, 3], [2, 2, 2, 2]])
    path = draw_fronts(
        {"exact": exact, "heuristic": heuristic},
        tmp_path / "fronts.png",
        exact="exact",
        title="test",
    )
    image = imread(path)
    assert colour_pixels(image, agv_colour(0)) > 50  # the heuristic's markers
    with pytest.raises(ValueError):
        draw_fronts({"a": [[1.0]]}, tmp_path / "one.png", objectives=("G1",))


def embedded_data(page: str) -> dict:
    """The JSON payload of a replay page."""
    match = re.search(r'<script type="application/json" id="matec-data">(.*?)</script>', page, re.S)
    assert match is not None
    return json.loads(match.group(1))


def test_replay_page_is_self_contained(reference: Instance, reference_schedule: Schedule) -> None:
    """No external script, style, image or link; the only URL is the SVG namespace."""
    page = schedule_html(reference_schedule, reference)
    assert re.findall(r"https?://[^\"' ]+", page) == ["http://www.w3.org/2000/svg"]
    assert not re.search(r"<(script|img|link|iframe)[^>]*\s(src|href)=", page)
    assert "@import" not in page and "url(" not in page


def test_replay_data_is_the_schedule(reference: Instance, reference_schedule: Schedule) -> None:
    """The embedded positions, load flags and verdict are the schedule's and the validator's."""
    data = embedded_data(schedule_html(reference_schedule, reference))
    assert data["valid"] is True and data["violations"] == []
    assert data["horizon"] == max(r.finish for r in reference_schedule.agvs)
    assert data["objectives"] == reference_schedule.objectives.as_dict()
    for agv, route in zip(data["agvs"], reference_schedule.agvs, strict=True):
        assert agv["positions"] == [list(c) for c in route.positions]
        assert agv["loaded"] == [int(f) for f in loaded_flags(route, reference)]


def test_replay_lists_violations_of_an_invalid_schedule(reference: Instance) -> None:
    """A conflicting schedule's replay says INVALID and carries each violation with its second."""
    schedule = Schedule(
        reference.name, [straight_route(reference, a, ts) for a, ts in REFERENCE_PLAN.items()]
    )
    report = validate_schedule(schedule, reference)
    page = schedule_html(schedule, reference)
    data = embedded_data(page)
    assert "INVALID schedule" in page and data["valid"] is False
    assert [(v["kind"], v["t"]) for v in data["violations"]] == [
        (v.kind, v.t) for v in report.violations
    ]


def test_cli_render_of_an_invalid_schedule_draws_it_and_exits_invalid(
    reference: Instance, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An invalid schedule is drawn (the picture shows the conflict) and the exit code says
    invalid (it was 0, as for a valid one)."""
    schedule = Schedule(
        reference.name, [straight_route(reference, a, ts) for a, ts in REFERENCE_PLAN.items()]
    )
    schedule_file, png = tmp_path / "bad.json", tmp_path / "bad.png"
    save_schedule(schedule, schedule_file)
    code = main(
        ["render", str(schedule_file), "instances/paper-10x10-5t-3a.json", "--png", str(png)]
    )
    assert code == ExitCode.INVALID == 1
    assert capsys.readouterr().out.startswith("INVALID") and imread(png).size > 0


def test_replay_payload_cannot_close_its_script_tag(
    reference: Instance, reference_schedule: Schedule
) -> None:
    """An instance name containing </script> stays inside the JSON payload."""
    evil = replace(reference, name="x</script><script>alert(1)</script>")
    schedule = Schedule(evil.name, reference_schedule.agvs)
    page = schedule_html(schedule, evil)
    assert "</script><script>alert(1)" not in page
    assert embedded_data(page)["instance"] == evil.name


def test_cli_render_writes_png_and_html(
    reference_schedule: Schedule, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`matec render` validates, then writes both files."""
    schedule_file = tmp_path / "s.json"
    save_schedule(reference_schedule, schedule_file)
    png, page = tmp_path / "s.png", tmp_path / "s.html"
    code = main(
        [
            "render",
            str(schedule_file),
            "instances/paper-10x10-5t-3a.json",
            "--png",
            str(png),
            "--html",
            str(page),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0 and out.startswith("valid")
    assert imread(png).size > 0
    assert embedded_data(page.read_text())["agvs"][0]["id"] == "A1"


def test_cli_render_errors_are_one_line(
    reference_schedule: Schedule, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """No output requested is a usage error (exit 2); a schedule for other AGVs exits 1 with a
    message, no traceback."""
    schedule_file = tmp_path / "s.json"
    save_schedule(reference_schedule, schedule_file)
    assert main(["render", str(schedule_file), "instances/paper-10x10-5t-3a.json"]) == 2
    assert "--png PATH, --html PATH" in capsys.readouterr().err
    code = main(
        [
            "render",
            str(schedule_file),
            "instances/tiny-6x6-3t-2a.json",
            "--png",
            str(tmp_path / "x.png"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 1 and "A3" in err and "Traceback" not in err


# ----- text from input files is drawn literally ------------------------------------------------
MATHTEXT = "$\\nosuchcommand{$ and $x_$"  # matplotlib's mathtext would fail on it
MARKUP = "<!--<script>&amp; </script><!--<script> \u2028\u2029 <\\/script>"


def test_png_text_is_drawn_literally(
    reference: Instance, reference_schedule: Schedule, tmp_path: Path
) -> None:
    """Dollar signs in a name, a schedule's instance field and its task lists are not mathtext:
    all three pictures are written."""
    odd = replace(reference, name=MATHTEXT)
    routes = [replace(r, tasks=(*r.tasks, MATHTEXT)) for r in reference_schedule.agvs]
    schedule = Schedule(MATHTEXT, routes, reference_schedule.objectives)
    for path in (
        draw_instance(odd, tmp_path / "i.png"),
        draw_schedule(schedule, odd, tmp_path / "s.png"),
        draw_fronts({MATHTEXT: [[1, 2, 3, 4], [2, 1, 4, 3]]}, tmp_path / "f.png", title=MATHTEXT),
    ):
        assert imread(path).size > 0


def test_cli_show_with_a_dollar_name_writes_the_png(
    reference: Instance, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`matec instance show --png` on an instance named with dollar signs: exit 0."""
    data = json.loads(Path("instances/paper-10x10-5t-3a.json").read_text(encoding="utf-8"))
    data["name"] = MATHTEXT
    source = tmp_path / "odd.json"
    source.write_text(json.dumps(data), encoding="utf-8")
    assert main(["instance", "show", str(source), "--png", str(tmp_path / "odd.png")]) == 0
    assert "Traceback" not in capsys.readouterr().err and (tmp_path / "odd.png").stat().st_size


def _data_block(page: str) -> str:
    """The text of the JSON data block, up to the first `</script` (where a browser ends it)."""
    start = page.index('<script type="application/json" id="matec-data">')
    start = page.index(">", start) + 1
    return page[start : page.index("</script", start)]


def test_replay_data_block_is_inert_in_script_context(
    reference: Instance, reference_schedule: Schedule
) -> None:
    """Markup in the instance name and in task lists cannot end, comment out or open a script
    block: the data block holds no '<', '>', '&' or U+2028/2029 and parses back to the names.
    (The loader refuses line separators in instance names; a schedule file's fields may hold
    them.)"""
    printable = MARKUP.replace("\u2028", "").replace("\u2029", "")
    odd = replace(reference, name=printable)
    routes = [replace(r, tasks=(*r.tasks, MARKUP)) for r in reference_schedule.agvs]
    page = schedule_html(Schedule(MARKUP, routes), odd)
    block = _data_block(page)
    for fragment in ("<", ">", "&", "\u2028", "\u2029"):
        assert fragment not in block
    data = json.loads(block)
    assert data["instance"] == MARKUP and all(a["tasks"][-1] == MARKUP for a in data["agvs"])
    assert "<!--" not in page and page.count("<script") == 3 and page.count("</script") == 3


def test_bound_plot_text_is_drawn_literally(tiny: Instance, tmp_path: Path) -> None:
    """The fronts-over-bounds picture too: dollar signs in labels and the title."""
    from matec.bounds import lower_bound_set
    from matec.bounds.plot import draw_fronts_over_bounds

    bounds = lower_bound_set(tiny, time_limit=5)
    path = draw_fronts_over_bounds(
        {MATHTEXT: [[100, 60, 30000, 20000]]}, bounds, tmp_path / "b.png", title=MATHTEXT
    )
    assert imread(path).size > 0
