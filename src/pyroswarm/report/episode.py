"""A run folder: summary.json, slots.csv, episode.gif and a self-contained report.html.

Everything is written into a staging folder that replaces the run folder whole, so a failed run never
leaves half a result. The HTML page has no external resources: the charts are inline SVG and the
animation is embedded as a base64 data URI.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
from pathlib import Path

import numpy as np

from pyroswarm.fire.engine import BURNING
from pyroswarm.fire.io import staged_output
from pyroswarm.mission.episode import SUMMARY_KEYS, Episode
from pyroswarm.report.animation import colour_frames, fire_window, frame_scale, reduce_states

SLOT_COLUMNS = ("slot", "burning", "predicted_next", "actual_next", "sorties_planned", "sorties_flown", "drops",
                "drops_lost", "overrun", "quenched", "distance_m", "bases_active", "battery_min", "battery_mean",
                "busy_drones", "swaps", "status", "solve_time_s", "gap")


def slots_csv(ep: Episode) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SLOT_COLUMNS)
    for s in ep.slots:
        row = []
        for c in SLOT_COLUMNS:
            v = getattr(s, c)
            row.append("" if v is None else (f"{v:.6g}" if isinstance(v, float) else v))
        w.writerow(row)
    return buf.getvalue()


def episode_frames(ep: Episode, max_px: int = 480) -> np.ndarray:
    """RGB frames [n, H, W, 3]: the fire at each slot's observation with the bases (white squares) and
    that slot's sorties (yellow lines, red where the drop came too late), then the final state.
    Framed on the fire and the bases (`fire_window`), not the whole landscape; a frame of more than
    max_px / 2 cells a side shows blocks of cells per pixel (`reduce_states`)."""
    from PIL import Image, ImageDraw

    r0, r1, c0, c1 = fire_window(ep.frames, ep.base_rc)
    px, f = frame_scale(r1 - r0, c1 - c0, max_px, min_px=2)
    rgb = colour_frames(reduce_states(ep.frames[:, r0:r1, c0:c1], f), px)

    def centre(r: int, c: int) -> tuple[int, int]:
        return ((c - c0) // f) * px + px // 2, ((r - r0) // f) * px + px // 2

    out = []
    for k in range(len(rgb)):
        im = Image.fromarray(rgb[k])
        dr = ImageDraw.Draw(im)
        if k < len(ep.slots):
            for br, bc, cr, cc, ok in ep.slots[k].paths:
                dr.line([centre(br, bc), centre(cr, cc)], fill=(255, 230, 60) if ok else (255, 40, 40), width=1)
        for r, c in ep.base_rc:
            x0, y0 = ((int(c) - c0) // f) * px, ((int(r) - r0) // f) * px
            dr.rectangle([x0, y0, x0 + px - 1, y0 + px - 1], outline=(255, 255, 255), fill=(20, 20, 20))
        out.append(np.asarray(im))
    return np.stack(out)


def gif_bytes(ep: Episode) -> bytes:
    import imageio.v3 as iio

    return iio.imwrite("<bytes>", episode_frames(ep), extension=".gif", duration=800, loop=0)


def _svg_lines(series: dict[str, list[float]], title: str, ylabel: str, width: int = 560, height: int = 220) -> str:
    """A small inline SVG line chart (no plotting library needed in the page)."""
    colours = ("#d9480f", "#1c7ed6", "#2b8a3e", "#862e9c")
    n = max((len(v) for v in series.values()), default=0)
    top = max((max(v) for v in series.values() if v), default=1.0) or 1.0
    left, bottom, right, up = 50, 30, 10, 25
    w, h = width - left - right, height - bottom - up

    def xy(i, v):
        x = left + (w * i / max(n - 1, 1))
        y = up + h - h * (v / top)
        return f"{x:.1f},{y:.1f}"

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" role="img" '
             f'aria-label="{html.escape(title)}">',
             f'<text x="{left}" y="16" font-size="13">{html.escape(title)}</text>',
             f'<line x1="{left}" y1="{up + h}" x2="{left + w}" y2="{up + h}" stroke="#555"/>',
             f'<line x1="{left}" y1="{up}" x2="{left}" y2="{up + h}" stroke="#555"/>',
             f'<text x="4" y="{up + 10}" font-size="11">{top:.3g}</text>',
             f'<text x="4" y="{up + h}" font-size="11">0</text>',
             f'<text x="{left + w - 60}" y="{height - 6}" font-size="11">slot</text>',
             f'<text x="{left + 4}" y="{height - 6}" font-size="11">{html.escape(ylabel)}</text>']
    for k, (name, v) in enumerate(series.items()):
        if not v:
            continue
        pts = " ".join(xy(i, val) for i, val in enumerate(v))
        c = colours[k % len(colours)]
        parts.append(f'<polyline fill="none" stroke="{c}" stroke-width="2" points="{pts}"/>')
        parts.append(f'<text x="{left + w - 150}" y="{up + 14 + 14 * k}" font-size="11" fill="{c}">'
                     f'{html.escape(name)}</text>')
    parts.append("</svg>")
    return "".join(parts)


def report_html(ep: Episode, gif: bytes) -> str:
    s = ep.summary
    rows = []
    for k in SUMMARY_KEYS:
        v = s[k]
        if k == "solve_time_s":
            v = f"{sum(v):.2f} total, {max(v, default=0.0):.2f} max over {len(v)} slots"
        elif k == "status":
            v = ", ".join(f"{n}x {st}" for st, n in sorted({x: v.count(x) for x in v}.items()))
        elif isinstance(v, float):
            v = f"{v:.2f}"
        rows.append(f'<tr><th scope="row">{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>')
    burning = [float(x.burning) for x in ep.slots]
    burning.append(float((ep.frames[-1] == BURNING).sum()))
    chart1 = _svg_lines({"burning cells (observed)": burning,
                         "predicted next burn": [x.predicted_next or 0.0 for x in ep.slots],
                         "actual next burn": [x.actual_next for x in ep.slots]}, "Fire over the slots", "cells")
    chart2 = _svg_lines({"solve time (s)": [x.solve_time_s for x in ep.slots]}, "Planner solve time per slot",
                        "seconds")
    data = base64.b64encode(gif).decode("ascii")
    title = f"pyroswarm: {s['scenario']} with {s['planner']}, seed {s['seed']}"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;max-width:900px;margin:2em auto;color:#222}}
table{{border-collapse:collapse}}th,td{{border:1px solid #ccc;padding:4px 10px;text-align:left}}
th{{background:#f4f4f4}}</style></head><body>
<h1>{html.escape(title)}</h1>
<h2>Summary</h2>
<table id="summary"><tbody>
{chr(10).join(rows)}
</tbody></table>
<h2>Burning cells over time</h2>
{chart1}
<h2>Solve time per slot</h2>
{chart2}
<h2>Animation</h2>
<p>Green unburned, red burning, dark burned out, blue quenched, grey non-fuel; white squares are bases,
yellow lines the slot's sorties (red: the drop came after the slot ended).</p>
<img id="animation" alt="episode animation" onload="this.dataset.decodedWidth = this.naturalWidth"
 src="data:image/gif;base64,{data}">
</body></html>
"""


SORTIE_COLUMNS = ("slot", "drone", "base", "cell", "row", "col", "order", "depart_min", "drop_min", "return_min",
                  "delivered", "cell_put_out", "reason")


def sorties_csv(ep: Episode) -> str:
    """Every planned sortie of the episode and what became of it (`pyroswarm.mission.env.SortieRecord`)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SORTIE_COLUMNS)
    for s in ep.slots:
        for r in s.sorties:
            row = []
            for c in SORTIE_COLUMNS:
                v = getattr(r, c)
                row.append("" if v is None else ("true" if v is True else "false" if v is False
                                                 else f"{v:.2f}" if isinstance(v, float) else v))
            w.writerow(row)
    return buf.getvalue()


def write_run(out: Path, ep: Episode) -> None:
    """Write the run folder `out` whole (staged, then swapped in)."""
    gif = gif_bytes(ep)
    with staged_output(Path(out)) as tmp:
        (tmp / "summary.json").write_text(json.dumps(ep.summary, indent=2) + "\n")
        (tmp / "slots.csv").write_text(slots_csv(ep))
        (tmp / "sorties.csv").write_text(sorties_csv(ep))
        from pyroswarm.report.geo import episode_geojson

        (tmp / "episode.geojson").write_text(json.dumps(episode_geojson(ep)) + "\n")
        if ep.scenario is not None:
            from pyroswarm.config import scenario_toml

            (tmp / "scenario.toml").write_text(scenario_toml(ep.scenario))
        (tmp / "episode.gif").write_bytes(gif)
        (tmp / "report.html").write_text(report_html(ep, gif))
