"""The run report's first screen: what happened beside the no-drones counterfactual, and what was
planned, in a fire manager's units."""

from __future__ import annotations

import json
import re

import pytest

from pyroswarm.cli import main


def _text(html: str, table_id: str) -> str:
    i = html.index(f'id="{table_id}"')
    return re.sub(r"\s+", " ", re.sub("<[^>]+>", " ", html[i : html.index("</table>", i)]))


def test_the_report_opens_with_the_outcome_beside_no_drones(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "--scenario", "sub40-two-fronts", "--planner", "greedy", "--out", str(out)]) == 0
    page = (out / "report.html").read_text()
    s = json.loads((out / "summary.json").read_text())
    head = _text(page, "headline")
    assert page.index('id="headline"') < page.index('id="summary"')  # first, before the file's keys
    assert "no drones" in head and f"{s['mission_cost']:,.1f}" in head
    ha = 100.0**2 / 1e4  # Sub40x40: 100 m cells
    assert f"{s['burned_cells'] * ha:,.1f} ha" in head and "contained yes" in head
    planned = _text(page, "planned")
    assert "40 x 40 cells of 100 m" in planned and "8 drones" in planned and "180 min after ignition" in planned
    saved = re.sub("<[^>]+>", "", page[page.index('id="saved"') : page.index("</p>", page.index('id="saved"'))])
    assert "ha" in saved and "value saved" in saved
    capsys.readouterr()


def test_the_report_has_a_map_per_slot_with_wind_north_and_scale(tmp_path, capsys):
    from pyroswarm.config import load_scenario
    from pyroswarm.mission.episode import run_episode
    from pyroswarm.report.episode import _nice_metres, slot_winds

    out = tmp_path / "r"
    assert main(["run", "--scenario", "forest20-a", "--planner", "greedy", "--out", str(out)]) == 0
    page = (out / "report.html").read_text()
    s = json.loads((out / "summary.json").read_text())
    assert page.count('<figure class="map">') == s["slots"] + 1  # each slot, then the end
    ep = run_episode("forest20-a", "greedy")
    w = load_scenario("forest20-a").weather
    assert slot_winds(ep) == [(w.ws_kmh, w.wd_deg)] * (s["slots"] + 1)
    assert [_nice_metres(m) for m in (0.5, 1, 999, 1000, 4999, 12000)] == [1.0, 1.0, 500.0, 1000.0, 2000.0, 10000.0]
    capsys.readouterr()


def test_compare_puts_other_planners_beside_it(tmp_path, capsys):
    out = tmp_path / "r"
    assert (
        main(
            [
                "run",
                "--scenario",
                "forest20-c",
                "--planner",
                "greedy",
                "--compare",
                "none,greedy-threat",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    page = (out / "report.html").read_text()
    i = page.index('id="headline"')
    head = page[i : page.index("</thead>", i)]
    assert head.index(">greedy<") < head.index(">none<") < head.index(">greedy-threat<") < head.index("no drones")
    assert (
        main(
            [
                "run",
                "--scenario",
                "forest20-c",
                "--planner",
                "greedy",
                "--compare",
                "nosuch",
                "--out",
                str(tmp_path / "x"),
            ]
        )
        == 2
    )
    assert "nosuch" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_the_forecasts_largest_miss_is_said():
    from types import SimpleNamespace

    from pyroswarm.report.episode import _miss_text

    slots = [
        SimpleNamespace(slot=0, predicted_next=12.0, actual_next=10.0),
        SimpleNamespace(slot=1, predicted_next=5.0, actual_next=10.0),
        SimpleNamespace(slot=2, predicted_next=None, actual_next=3.0),
    ]
    assert _miss_text(SimpleNamespace(slots=slots)) == "The forecast's largest miss was -50 % (slot 1)."
    assert "no forecast" in _miss_text(SimpleNamespace(slots=slots[2:]))


@pytest.mark.slow
def test_the_run_report_reads_in_a_browser_at_1280_px(tmp_path, capsys, headless):
    from PIL import Image

    out = tmp_path / "r"
    assert main(["run", "--scenario", "forest20-d", "--planner", "greedy", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    dom = headless(out / "report.html", tmp_path / "run.png", 1280, 1400)
    first = dom.index("<h2>")
    assert dom[first:].startswith("<h2>What happened</h2>")  # the outcome first
    head = dom[dom.index('id="headline"') :]
    head = head[: head.index("</table>")]
    assert "no drones" in head and "ha (" in head and f"{s['mission_cost']:,.1f}" in head
    assert dom.count('<figure class="map">') == s["slots"] + 1
    with Image.open(tmp_path / "run.png") as im:  # the first screen, as a reader sees it at 1280 px
        assert im.size == (1280, 1400)
        colours = im.convert("RGB").resize((128, 140)).getcolors(maxcolors=100_000)
        assert colours is not None and len(colours) > 30
    capsys.readouterr()


def test_the_bases_table_adds_up_to_the_run(tmp_path, capsys):
    import csv

    out = tmp_path / "r"
    assert main(["run", "--scenario", "sub40-two-fronts", "--planner", "greedy", "--out", str(out)]) == 0
    page = (out / "report.html").read_text()
    rows = list(csv.DictReader((out / "sorties.csv").open()))
    i = page.index('id="bases"')
    body = page[page.index("<tbody>", i) : page.index("</tbody>", i)]
    cells = [re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", tr) for tr in re.findall(r"<tr>.*?</tr>", body)]
    table = {r[0]: r[1:] for r in cells}
    for base, cells in table.items():
        flown = [r for r in rows if r["base"] == base and r["depart_min_from_slot_start"]]
        assert int(cells[1]) == len(flown) and int(cells[2]) == sum(r["delivered"] == "true" for r in flown)
    assert sum(int(c[1]) for c in table.values()) == json.loads((out / "summary.json").read_text())["sorties"]
    planned = _text(page, "planned")
    assert "km/h, from" in planned and "over the" in planned  # the weather file's winds over the slots
    capsys.readouterr()


@pytest.mark.slow
def test_the_run_report_prints_on_a4_pages(tmp_path, capsys):
    """Chromium's print of the briefing: A4 pages (595 x 842 pt), the animation left out of print (its
    maps are printed), a page count the slots account for."""
    import re
    import shutil
    import subprocess

    browser = next(
        (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None
    )
    if browser is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    out = tmp_path / "r"
    assert main(["run", "--scenario", "forest20-a", "--planner", "greedy", "--out", str(out)]) == 0
    page = (out / "report.html").read_text()
    assert "@page{size:A4" in page and "#animation{display:none}" in page
    pdf = tmp_path / "report.pdf"
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--no-pdf-header-footer",
    ]
    subprocess.run(
        [browser, *flags, f"--print-to-pdf={pdf}", (out / "report.html").as_uri()], capture_output=True, timeout=120
    )
    data = pdf.read_bytes()
    boxes = re.findall(rb"/MediaBox\s*\[\s*0 0 ([\d.]+) ([\d.]+)\s*\]", data)
    assert boxes and all(abs(float(w) - 595) < 2 and abs(float(h) - 842) < 2 for w, h in boxes)
    slots = json.loads((out / "summary.json").read_text())["slots"]
    assert 1 <= len(boxes) <= 4 + slots  # the briefing, a map per slot at two to a row, the tables and charts
    capsys.readouterr()
