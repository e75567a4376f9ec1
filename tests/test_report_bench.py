"""The bench's comparison report: sortable tables, win / tie / loss against a reference, paired ratios,
a Dolan-More performance profile, one colour per planner in every report."""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.report.bench import PLANNER_COLOURS, TIE, colour, profile, win_tie_loss


def test_win_tie_loss_and_the_profile_on_a_small_case():
    costs = {"a": {"p": 1.0, "q": 2.0}, "b": {"p": 5.0, "q": 5.0 * (1 + TIE / 2)}, "c": {"p": 9.0, "q": 3.0}}
    assert win_tie_loss(costs, "p", "q") == (1, 1, 1)
    assert win_tie_loss(costs, "q", "p") == (1, 1, 1)
    prof = profile(costs, ["p", "q"], shift=0.0)
    # by hand: best per scenario 1, 5, 3 -> p's ratios 1, 1, 3; q's 2, 1.0005, 1
    assert np.allclose(prof["p"], [1.0, 1.0, 3.0]) and np.allclose(prof["q"], [1.0, 1 + TIE / 2, 2.0])
    for r in prof.values():  # rho(1): the share of scenarios where the planner is (one of) the best
        assert np.all(r >= 1.0)


def test_each_planner_keeps_its_colour():
    assert colour("mip-ccro") == PLANNER_COLOURS["mip-ccro"] and colour("greedy") != colour("mip-ccro")
    assert colour("mymod:plan") == colour("mymod:plan") and colour("mymod:plan") not in PLANNER_COLOURS.values()


def _cells(page: str, table_id: str) -> list[list[str]]:
    i = page.index(f'id="{table_id}"')
    body = page[page.index("<tbody>", i) : page.index("</tbody>", i)]
    return [
        [re.sub("<[^>]+>", "", c) for c in re.findall(r"<td[^>]*>.*?</td>", row)]
        for row in re.findall(r"<tr>.*?</tr>", body, flags=re.S)
    ]


@pytest.mark.parametrize("order", [("greedy", "none", "greedy-threat"), ("none", "greedy-threat", "greedy")])
def test_the_report_compares_against_greedy_whatever_the_order(tmp_path, capsys, order):
    out = tmp_path / "b"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                "forest20-a,forest20-c",
                "--planners",
                ",".join(order),
                "--seeds",
                "2",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    page = (out / "report.html").read_text()
    assert 'class="sortable"' in page and "<script>" in page and "bench --scenarios" in page
    rows = {r[0]: r for r in _cells(page, "overall")}
    assert set(rows) == set(order)
    eps = list(csv.DictReader((out / "episodes.csv").open()))
    mean = {
        (s, p): np.mean([float(r["mission_cost"]) for r in eps if r["scenario"] == s and r["planner"] == p])
        for s in ("forest20-a", "forest20-c")
        for p in order
    }
    for p in order:  # the counts follow from the per-scenario means
        w = sum(mean[(s, p)] < mean[(s, "greedy")] * (1 - TIE) for s in ("forest20-a", "forest20-c"))
        assert int(rows[p][5]) == w and int(rows[p][5]) + int(rows[p][6]) + int(rows[p][7]) == 2
    assert rows["greedy"][6] == "2"  # greedy ties with itself everywhere
    assert page.count("<svg") >= 2 + 5  # paired ratios, profile, and the charts per metric
    assert PLANNER_COLOURS["greedy"] in page and PLANNER_COLOURS["none"] in page
    capsys.readouterr()


@pytest.mark.slow
def test_the_bench_report_reads_in_a_browser_at_1280_px(tmp_path, capsys, headless):
    """Headless Chromium: the comparison is real tables (not Markdown in a <pre>), sortable, with the
    charts' axes labelled; the page renders at 1280 px."""
    from PIL import Image

    out = tmp_path / "b"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                "forest20-a,forest20-c,forest20-b",
                "--planners",
                "greedy,none",
                "--seeds",
                "1",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    dom = headless(out / "report.html", tmp_path / "bench.png")
    i = dom.index('id="overall"')
    overall = dom[i : dom.index("</table>", i)]
    assert overall.count("<tr>") == 1 + 2 and "wins vs greedy" in overall
    per = dom[dom.index('id="per-scenario"') :]
    assert per[: per.index("</table>")].count("<tr>") == 1 + 3
    assert dom.count('class="sortable"') == 2 and "<script>" in dom
    svgs = re.findall(r"<svg.*?</svg>", dom, flags=re.S)
    profile_svg = next(s for s in svgs if "share of scenarios" in s)  # the profile's axis, in the chart itself
    assert "tau" in profile_svg and "greedy" in profile_svg and "none" in profile_svg  # its x axis, its legend
    assert any("mission cost / greedy" in s for s in svgs)  # the paired ratios' axis
    with Image.open(tmp_path / "bench.png") as im:
        assert im.size == (1280, 2000)
        colours = im.convert("RGB").resize((128, 200)).getcolors(maxcolors=100_000)
        assert colours is not None and len(colours) > 30  # a rendered page, not a blank one
    capsys.readouterr()


@pytest.mark.slow
def test_clicking_a_heading_sorts_the_table_in_a_browser(tmp_path, capsys, headless):
    """The report's own sorter, run by Chromium: a click on a number column's heading orders the rows
    by its values (data-v), a second click reverses them, and a text column sorts as text."""
    out = tmp_path / "b"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                "forest20-a,forest20-c,forest20-b",
                "--planners",
                "greedy,none",
                "--seeds",
                "1",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    page = (out / "report.html").read_text()
    heads = re.findall(r"<th>(.*?)</th>", page[page.index('id="per-scenario"') :].split("</thead>")[0])
    assert heads == ["scenario", "greedy", "none"]  # scenario, then each planner's mean mission cost
    num = 1
    clicks = f"""<script>
var t = document.getElementById("per-scenario"), th = t.tHead.rows[0].cells;
function order() {{ return Array.from(t.tBodies[0].rows).map(function (r) {{
  return r.cells[{num}].dataset.v || r.cells[{num}].textContent; }}).join("|"); }}
th[{num}].click(); var up = order(); th[{num}].click(); var down = order(); th[0].click();
var text = Array.from(t.tBodies[0].rows).map(function (r) {{ return r.cells[0].textContent; }}).join("|");
document.body.insertAdjacentHTML("beforeend", '<pre id="probe">' + up + "#" + down + "#" + text + "</pre>");
</script>"""
    probe_page = tmp_path / "probe.html"
    probe_page.write_text(page.replace("</body>", clicks + "</body>"))
    dom = headless(probe_page, tmp_path / "probe.png")
    up, down, text = re.findall(r'<pre id="probe">(.*?)</pre>', dom)[-1].split("#")  # (the script holds one too)
    values = [float(v.replace(",", "")) for v in up.split("|")]
    assert len(values) == 3 and values == sorted(values)
    assert down.split("|") == up.split("|")[::-1]
    assert text.split("|") == sorted(text.split("|"))
    capsys.readouterr()
