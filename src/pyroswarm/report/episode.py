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
from pathlib import Path

import numpy as np

from pyroswarm.fire.engine import BURNED, BURNING, QUENCHED
from pyroswarm.mission.episode import SUMMARY_KEYS, Episode
from pyroswarm.outputs import staged_output
from pyroswarm.report.animation import KEY, STATE_COLOURS, colour_frames, fire_window, frame_scale, reduce_states

SLOT_COLUMNS = (
    "slot",
    "burning",
    "predicted_next",
    "actual_next",
    "sorties_planned",
    "sorties_flown",
    "drops",
    "drops_lost",
    "overrun",
    "quenched",
    "distance_m",
    "bases_active",
    "battery_min",
    "battery_mean",
    "busy_drones",
    "swaps",
    "status",
    "solve_time_s",
    "gap",
    "plan_wall_s",
    "over_time_limit",
)


def _records_csv(columns: tuple[str, ...], records, floats: str) -> str:
    """CSV of the named attributes of each record: None empty, booleans true/false, floats as `floats`."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in records:
        row = []
        for c in columns:
            v = getattr(r, c)
            row.append(
                ""
                if v is None
                else "true"
                if v is True
                else "false"
                if v is False
                else format(v, floats)
                if isinstance(v, float)
                else v
            )
        w.writerow(row)
    return buf.getvalue()


def slots_csv(ep: Episode) -> str:
    return _records_csv(SLOT_COLUMNS, ep.slots, ".6g")


LATE = (230, 40, 230)  # magenta: a sortie whose drop came after the slot (not the burning red)
FLOWN = (255, 230, 60)
VALUED = (0, 0, 0)  # outline of the cells worth more than an ordinary one (landscape.values, communities)


def slot_winds(ep: Episode) -> list[tuple[float, float] | None]:
    """(wind km/h, direction it blows from, degrees) at each frame's observation (the slots, then the
    end), from the scenario's weather; None where it cannot be read (no scenario, a missing file)."""
    n = len(ep.frames)
    scn = getattr(ep, "scenario", None)
    if scn is None:
        return [None] * n
    wv = scn.weather
    if wv.file is None:
        return [(float(wv.ws_kmh), float(wv.wd_deg))] * n
    from pyroswarm.config import weather_path
    from pyroswarm.errors import InputError
    from pyroswarm.fire.weather import read_weather

    lsc = getattr(ep, "landscape", None)
    try:
        w = read_weather(weather_path(scn, lsc.folder if lsc is not None else None), hold_last=True)
    except (InputError, OSError):
        return [None] * n
    g = scn.general
    start = round(g.detection_delay_minutes / g.slot_minutes)  # the fire period each observation opens
    return [w.rows_tuple(w.row_for_period(start + k, g.slot_minutes))[:2] for k in range(n)]


def _nice_metres(limit_m: float) -> float:
    """The longest of 1, 2, 5 x 10^k metres within limit_m (a scale bar's length)."""
    best = 1.0
    for e in range(0, 6):
        for m in (1, 2, 5):
            if m * 10**e <= limit_m:
                best = float(m * 10**e)
    return best


def episode_frames(ep: Episode, max_px: int = 480) -> np.ndarray:
    """RGB frames [n, H, W, 3]: the fire at each slot's observation with the bases (white squares) and
    that slot's sorties (yellow lines, magenta where the drop came too late), then the final state;
    each stamped with its slot and hours since detection, over a colour key. Framed on the fire and
    the bases (`fire_window`), not the whole landscape; a frame of more than max_px / 2 cells a side
    shows blocks of cells per pixel (`reduce_states`)."""
    from PIL import Image, ImageDraw

    rows, cols = ep.frames.shape[1:]
    valued = np.zeros((rows, cols), dtype=bool)
    lsc = getattr(ep, "landscape", None)  # an episode-like record without one shows no values
    if lsc is not None and lsc.value.size == rows * cols:
        valued = lsc.value.reshape(rows, cols) > 1.0
    r0, r1, c0, c1 = fire_window(
        ep.frames, np.concatenate([np.asarray(ep.base_rc).reshape(-1, 2), np.argwhere(valued)])
    )
    margin = 76  # right of the map: north, the wind and the scale, never over the fire
    px, f = frame_scale(r1 - r0, c1 - c0, max_px - margin, min_px=2)  # the frame, margin included, in max_px
    rgb = colour_frames(reduce_states(ep.frames[:, r0:r1, c0:c1], f), px)
    edge = _outline(valued[r0:r1, c0:c1], f, px)
    rgb[:, edge] = VALUED
    hours = (ep.scenario.general.slot_minutes / 60.0) if ep.scenario is not None else 1.0
    width = max(rgb.shape[2] + margin, 360)  # and room for the key
    top, bottom = 16, 30

    def centre(r: int, c: int) -> tuple[int, int]:
        return ((c - c0) // f) * px + px // 2, top + ((r - r0) // f) * px + px // 2

    winds = slot_winds(ep)
    cell_m = float(lsc.cell_size_m) if lsc is not None else 0.0
    out = []
    for k in range(len(rgb)):
        im = Image.new("RGB", (width, rgb.shape[1] + top + bottom), (255, 255, 255))
        im.paste(Image.fromarray(rgb[k]), (0, top))
        dr = ImageDraw.Draw(im)
        end = k >= len(ep.slots)
        dr.text((2, 2), f"{'end' if end else f'slot {k}'}, {k * hours:g} h after detection", fill=(0, 0, 0))
        if not end:
            for br, bc, cr, cc, ok in ep.slots[k].paths:
                dr.line([centre(br, bc), centre(cr, cc)], fill=FLOWN if ok else LATE, width=1)
        _compass(dr, winds[k], rgb.shape[2] + margin, top)
        names = [b.name for b in ep.scenario.bases] if ep.scenario is not None else []
        for j, (r, c) in enumerate(ep.base_rc):
            x0, y0 = ((int(c) - c0) // f) * px, top + ((int(r) - r0) // f) * px
            side = max(px, 4)
            dr.rectangle([x0, y0, x0 + side - 1, y0 + side - 1], outline=(0, 0, 0), fill=(255, 255, 255))
            if j < len(names):  # the base's name beside it, kept inside the frame
                tx = (
                    x0 + side + 2
                    if x0 + side + 2 + dr.textlength(names[j]) < rgb.shape[2]
                    else x0 - 2 - dr.textlength(names[j])
                )
                dr.text((tx, max(top, y0 - 2)), names[j], fill=(0, 0, 0))
        if cell_m:  # a scale bar in the margin, under the compass
            metres = _nice_metres((margin - 14) * f * cell_m / px)
            bar = metres * px / (f * cell_m)
            xb, yb = rgb.shape[2] + 8, top + 74
            dr.line([(xb, yb), (xb + bar, yb)], fill=(0, 0, 0), width=2)
            dr.line([(xb, yb - 3), (xb, yb + 3)], fill=(0, 0, 0), width=1)
            dr.line([(xb + bar, yb - 3), (xb + bar, yb + 3)], fill=(0, 0, 0), width=1)
            label = f"{metres / 1000:g} km" if metres >= 1000 else f"{metres:g} m"
            dr.text((xb, yb + 5), label, fill=(0, 0, 0))
        y = top + rgb.shape[1] + 4
        x = 2
        for name, state in KEY:
            dr.rectangle([x, y, x + 9, y + 9], fill=STATE_COLOURS[state], outline=(0, 0, 0))
            dr.text((x + 12, y - 1), name, fill=(0, 0, 0))
            x += 14 + int(dr.textlength(name)) + 8
        y += 13
        dr.rectangle([2, y, 11, y + 9], fill=(255, 255, 255), outline=(0, 0, 0))
        dr.text((14, y - 1), "base", fill=(0, 0, 0))
        dr.line([(50, y + 5), (62, y + 5)], fill=FLOWN, width=2)
        dr.text((65, y - 1), "sortie", fill=(0, 0, 0))
        dr.line([(110, y + 5), (122, y + 5)], fill=LATE, width=2)
        dr.text((125, y - 1), "drop too late", fill=(0, 0, 0))
        if valued.any():
            x = 135 + int(dr.textlength("drop too late")) + 10
            dr.rectangle([x, y, x + 9, y + 9], outline=VALUED, width=1)
            dr.text((x + 12, y - 1), "valued cells (worth > 1)", fill=(0, 0, 0))
        out.append(np.asarray(im))
    return np.stack(out)


def _compass(dr, wind: tuple[float, float] | None, width: int, top: int) -> None:
    """North and the wind in the margin right of the map (`width`: its right edge): an arrow up marked
    N, and an arrow the way the wind blows (downwind of the direction it comes from) with its speed."""
    import math

    x, y = width - 14, top + 22
    dr.rectangle([width - 70, top + 2, width - 2, top + 58], fill=(255, 255, 255), outline=(120, 120, 120))
    dr.line([(x, y + 12), (x, y - 12)], fill=(0, 0, 0), width=2)
    dr.polygon([(x, y - 16), (x - 4, y - 8), (x + 4, y - 8)], fill=(0, 0, 0))
    dr.text((x - 3, y + 14), "N", fill=(0, 0, 0))
    if wind is None:
        return
    ws, wd = wind
    to = math.radians(wd + 180.0)  # the wind blows toward the opposite of where it comes from
    cx, cy, ln = width - 44, top + 24, 13
    dx, dy = math.sin(to) * ln, -math.cos(to) * ln
    dr.line([(cx - dx, cy - dy), (cx + dx, cy + dy)], fill=(30, 30, 160), width=2)
    hx, hy = math.sin(to), -math.cos(to)
    dr.polygon(
        [
            (cx + dx + 3 * hx, cy + dy + 3 * hy),
            (cx + dx - 4 * hy - 2 * hx, cy + dy + 4 * hx - 2 * hy),
            (cx + dx + 4 * hy - 2 * hx, cy + dy - 4 * hx - 2 * hy),
        ],
        fill=(30, 30, 160),
    )
    dr.text((width - 66, top + 42), f"{ws:.0f} km/h", fill=(30, 30, 160))


def _outline(valued: np.ndarray, f: int, px: int) -> np.ndarray:
    """bool [H, W] pixels of a frame: the edge pixels of the blocks (f x f cells, px pixels a side)
    holding a valued cell, where the next block is not valued (or past the frame), so each cluster of
    valued cells is drawn as one outline over its fire states."""
    rows, cols = valued.shape
    br, bc = -(-rows // f), -(-cols // f)
    pad = np.zeros((br * f, bc * f), dtype=bool)
    pad[:rows, :cols] = valued
    blocks = pad.reshape(br, f, bc, f).any(axis=(1, 3))
    pix = np.kron(blocks, np.ones((px, px), dtype=bool)).astype(bool)
    inner = np.zeros_like(pix)
    inner[1:-1, 1:-1] = pix[1:-1, 1:-1] & pix[:-2, 1:-1] & pix[2:, 1:-1] & pix[1:-1, :-2] & pix[1:-1, 2:]
    return pix & ~inner


def gif_bytes(ep: Episode, frames: np.ndarray | None = None) -> bytes:
    import imageio.v3 as iio

    frames = episode_frames(ep) if frames is None else frames
    return iio.imwrite("<bytes>", frames, extension=".gif", duration=800, loop=0)


def _maps_html(ep: Episode, frames: np.ndarray) -> str:
    """Each frame of the animation as a map of its own (PNG data URIs), slot by slot."""
    import imageio.v3 as iio

    figs = []
    for k, frame in enumerate(frames):
        data = base64.b64encode(iio.imwrite("<bytes>", frame, extension=".png")).decode("ascii")
        label = f"slot {k}" if k < len(ep.slots) else "the end"
        figs.append(
            f'<figure class="map"><img alt="map, {label}" src="data:image/png;base64,{data}">'
            f"<figcaption>{label}</figcaption></figure>"
        )
    return "\n".join(figs)


# what each summary.json key means, with its unit (report.html's summary table)
SUMMARY_MEANING = {
    "scenario": "scenario name",
    "planner": "planner",
    "seed": "episode seed",
    "extinguished": "no cell burning at the end",
    "rounds": "slots until extinguished (empty if never)",
    "burned_cells": "cells that ever burned (put-out cells included)",
    "value_lost": "value of those cells, in ordinary cells (landscape.values, communities; else 1 a cell)",
    "burn_cost": "the same value, as the mission charges it (burn weight x what was added after detection)",
    "moves": "distance flown, in cells (metres / cell size)",
    "moves_m": "distance flown, metres",
    "drops": "drops delivered in time",
    "sorties_overrun": "sorties whose drop was lost or that were not flown",
    "battery_swaps": "batteries swapped (below the swap level after a slot)",
    "solve_time_s": "planner seconds per slot",
    "status": "planner status per slot",
}


def _charts(ep: Episode) -> tuple[str, str, str]:
    """Three inline SVG charts (matplotlib): the fire (cells burning, and burned so far) at each
    observation; the predictor's next burn against what happened; planner time and gap per slot."""
    from matplotlib.ticker import MaxNLocator

    from pyroswarm.report.charts import pyplot
    from pyroswarm.report.charts import to_svg as _svg

    plt = pyplot()

    n = len(ep.slots)
    obs = np.arange(n + 1)
    burning = [(f == BURNING).sum() for f in ep.frames]
    footprint = [((f == BURNING) | (f == BURNED) | (f == QUENCHED)).sum() for f in ep.frames]

    def axes(ylabel: str):
        fig, ax = plt.subplots(figsize=(7.0, 2.8))
        ax.set_xlabel("slot (0 = the fire's detection)")
        ax.set_ylabel(ylabel)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
        return fig, ax

    fig, ax = axes("cells")
    ax.plot(obs, footprint, "-o", color="#5c3d2e", ms=3, label="burned so far (incl. burning, put out)")
    ax.plot(obs, burning, "-o", color="#d9480f", ms=3, label="burning")
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8)
    fire = _svg(fig)
    fig, ax = axes("value burning or burned")
    slots = np.arange(n)
    pred = [np.nan if x.predicted_next is None else x.predicted_next for x in ep.slots]
    ax.plot(slots + 1, pred, "--s", color="#1c7ed6", ms=3, label="predicted for the next slot (Convex-NN-SQ)")
    actual = [x.actual_next for x in ep.slots]
    ax.plot(slots + 1, actual, "-o", color="#2b8a3e", ms=3, label="what happened")
    for k, (p, a) in enumerate(zip(pred, actual, strict=True)):  # each forecast's miss, where it has one
        if np.isfinite(p) and a > 0:
            ax.annotate(
                f"{100 * (p / a - 1):+.0f} %", (k + 1, p), ha="center", va="bottom", fontsize=7, color="#1c7ed6"
            )
    ax.set_title("labels: predicted / what happened - 1", fontsize=8, loc="left")
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8)
    pred_svg = _svg(fig)
    fig, ax = axes("seconds")
    ax.bar(slots, [x.solve_time_s for x in ep.slots], color="#868e96", label="planner time")
    for x in ep.slots:
        if x.gap is not None:
            ax.annotate(f"{100 * x.gap:.2f} %", (x.slot, x.solve_time_s), ha="center", va="bottom", fontsize=7)
    ax.set_title("bar labels: the plan's proven gap", fontsize=8, loc="left")
    times = _svg(fig)
    return fire, pred_svg, times


def _miss_text(ep: Episode) -> str:
    """One sentence: the predictor's largest relative miss over the slots, and where."""
    misses = [
        (x.predicted_next / x.actual_next - 1.0, x.slot)
        for x in ep.slots
        if x.predicted_next is not None and x.actual_next > 0
    ]
    if not misses:
        return "This planner made no forecast."
    miss, slot = max(misses, key=lambda m: abs(m[0]))
    return f"The forecast's largest miss was {100 * miss:+.0f} % (slot {slot})."


def _decision_rows(ep: Episode) -> list[str]:
    out = []
    for x in ep.slots:
        closed = ", ".join(x.bases_unsafe) if x.bases_unsafe else ""
        cells = [
            x.slot,
            x.burning,
            x.sorties_planned,
            x.sorties_flown,
            x.drops,
            x.drops_lost,
            x.quenched,
            x.bases_active,
            closed,
            x.status,
            "" if x.gap is None else f"{100 * x.gap:.2f}",
            f"{x.solve_time_s:.2f}",
        ]
        out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
    return out


def _valued_text(ep: Episode) -> str:
    s = ep.summary
    if not s.get("valued_cells"):
        return "none in this scenario, every cell is worth 1"
    return (
        f"{s['valued_cells']} cells, {s.get('valued_cells_burned', 0)} of them burned; value lost "
        f"{s['value_lost']:.2f} ordinary cells"
    )


def _cost_parts(ep: Episode) -> dict[str, float]:
    """The mission cost's parts by the scenario's weights: burn (value added after detection), bases
    (bases used, summed over slots) and flying (metres)."""
    w = ep.scenario.objective
    bases = sum(x.bases_active for x in ep.slots)
    fly = w.move * float(ep.summary["moves_m"])
    return {"burn": float(ep.summary["mission_cost"]) - w.base * bases - fly, "bases": w.base * bases, "flying": fly}


def _briefing(ep: Episode, base: Episode | None, others: tuple = ()) -> str:
    """The report's first screen: what happened (area in ha, value lost, contained or not and when,
    the mission cost and its parts), beside the no-drones counterfactual when given; then what was
    planned (landscape, weather, fleet per base, slots, detection delay, weights)."""
    s, scn = ep.summary, ep.scenario
    ha = (ep.landscape.cell_size_m if ep.landscape is not None else 100.0) ** 2 / 1e4
    slot_h = scn.general.slot_minutes / 60.0

    def when(e: Episode) -> str:
        r = e.summary["rounds"]
        if e.summary["extinguished"]:
            return f"yes, after {r} slot{'s' if r != 1 else ''} ({r * slot_h:g} h from detection)"
        return f"no: still burning after {e.summary['slots']} slots ({e.summary['slots'] * slot_h:g} h)"

    def col(e: Episode) -> list[str]:
        parts = _cost_parts(e)
        return [
            f"{e.summary['burned_cells'] * ha:,.1f} ha ({e.summary['burned_cells']} cells)",
            f"{e.summary['value_lost']:,.1f}",
            when(e),
            f"{e.summary['mission_cost']:,.1f}",
            f"{parts['burn']:,.1f} burn + {parts['bases']:,.1f} bases + {parts['flying']:,.1f} flying",
            f"{e.summary['sorties']} sorties, {e.summary['moves_m'] / 1000:,.1f} km flown",
        ]

    names = [
        "area burned",
        "value lost (ordinary cells)",
        "contained",
        "mission cost (the scenario's weights)",
        "its parts",
        "flying",
    ]
    cols = [col(ep)] + [col(o) for o in others] + ([col(base)] if base is not None else [])
    head = (
        f"<th>{html.escape(s['planner'])}</th>"
        + "".join(f"<th>{html.escape(o.summary['planner'])}</th>" for o in others)
        + ("<th>no drones</th>" if base is not None else "")
    )
    rows = "\n".join(
        f'<tr><th scope="row">{n}</th>' + "".join(f"<td>{html.escape(c[k])}</td>" for c in cols) + "</tr>"
        for k, n in enumerate(names)
    )
    saved = ""
    if base is not None:
        d = base.summary["burned_cells"] - s["burned_cells"]
        saved = (
            f'<p id="saved">Against flying nothing: {d * ha:,.1f} ha ({d} cells) and '
            f"{base.summary['value_lost'] - s['value_lost']:,.1f} of value saved, mission cost "
            f"{base.summary['mission_cost'] - s['mission_cost']:,.1f} lower.</p>"
        )
    lv, wv, g, o = scn.landscape, scn.weather, scn.general, scn.objective
    lsc = ep.landscape
    size = (
        f"{lsc.rows} x {lsc.cols} cells of {lsc.cell_size_m:g} m ({lsc.rows * lsc.cols * ha:,.0f} ha)"
        if lsc is not None
        else ""
    )
    land = f"{lv.instance or 'generated patchy landscape'}, {size}"
    weather = (
        f"hourly weather from {wv.file}"
        if wv.file is not None
        else f"constant wind {wv.ws_kmh:g} km/h from {wv.wd_deg:g} degrees, FFMC {wv.ffmc:g}, BUI {wv.bui:g}"
    )
    winds = [w for w in slot_winds(ep)[:-1] if w is not None] if wv.file is not None else []
    if winds:  # what the mission's slots saw of the file
        ws, wd = [w[0] for w in winds], [w[1] for w in winds]
        weather += (
            f": wind {min(ws):.0f}-{max(ws):.0f} km/h, from {min(wd):.0f}-{max(wd):.0f} degrees over "
            f"the {len(winds)} slots"
        )
    fleet = "; ".join(f"{b.name} (row {b.row}, col {b.col}): {b.drones} drones" for b in scn.bases)
    plan = [
        ("landscape", land),
        ("weather", weather),
        ("fleet", fleet),
        (
            "slots",
            f"{g.horizon_slots} of {g.slot_minutes:g} min; the fire found {g.detection_delay_minutes:g} "
            f"min after ignition",
        ),
        ("weights", f"burn {o.burn:g} per unit of value, {o.base:g} per base used a slot, {o.move:g} per metre"),
    ]
    planned = "\n".join(f'<tr><th scope="row">{k}</th><td>{html.escape(v)}</td></tr>' for k, v in plan)
    cell_m = lsc.cell_size_m if lsc is not None else 100.0
    use = []
    for b in scn.bases:  # per base: what it flew, and the slots the safety rule closed it
        flown = [x for sl in ep.slots for x in sl.sorties if x.base == b.name and x.depart_min is not None]
        km = sum(2.0 * np.hypot(x.row - b.row, x.col - b.col) * cell_m for x in flown) / 1000.0
        closed = sum(b.name in sl.bases_unsafe for sl in ep.slots)
        use.append(
            f'<tr><th scope="row">{html.escape(b.name)}</th><td>{b.drones}</td><td>{len(flown)}</td>'
            f"<td>{sum(x.delivered for x in flown)}</td><td>{km:,.1f}</td><td>{closed}</td></tr>"
        )
    use_heads = "".join(
        f"<th>{h}</th>"
        for h in (
            "base",
            "drones",
            "sorties flown",
            "drops in time",
            "km flown (there and back)",
            "slots closed (fire too near)",
        )
    )
    return f"""<h2>What happened</h2>
<table id="headline"><thead><tr><th></th>{head}</tr></thead><tbody>
{rows}
</tbody></table>
{saved}
<h2>What was planned</h2>
<table id="planned"><tbody>
{planned}
</tbody></table>
<h2>The bases</h2>
<table id="bases"><thead><tr>{use_heads}</tr></thead><tbody>
{chr(10).join(use)}
</tbody></table>"""


def report_html(
    ep: Episode, gif: bytes, base: Episode | None = None, frames: np.ndarray | None = None, others: tuple = ()
) -> str:
    s = ep.summary
    maps = (
        ""
        if frames is None
        else (
            "<h2>Maps, slot by slot</h2>\n<p>The fire at each slot's observation, what burned and what drones put "
            "out, the bases by name with the slot's sorties, the valued cells outlined, north, the wind (its "
            "speed, and an arrow the way it blows) and a scale bar; the animation below plays the same maps.</p>\n"
            f'<div id="maps">{_maps_html(ep, frames)}</div>'
        )
    )
    rows = []
    for k in SUMMARY_KEYS:
        v = s[k]
        if k == "solve_time_s":
            v = f"{sum(v):.2f} total, {max(v, default=0.0):.2f} max over {len(v)} slots"
        elif k == "status":
            v = ", ".join(f"{n}x {st}" for st, n in sorted({x: v.count(x) for x in v}.items()))
        elif isinstance(v, float):
            v = f"{v:.2f}"
        rows.append(
            f'<tr data-key="{html.escape(k)}"><th scope="row">{html.escape(k)}</th>'
            f"<td>{html.escape(str(v))}</td><td>{html.escape(SUMMARY_MEANING.get(k, ''))}</td></tr>"
        )
    fire, pred, times = _charts(ep)
    safe = ""
    if ep.scenario is not None:
        safe = (
            f" A base is closed for a slot when a burning cell is within "
            f"{ep.scenario.safety.safe_distance_m:g} m of it (the safety rule)."
        )
    heads = [
        "slot",
        "burning (cells)",
        "sorties planned",
        "sorties flown",
        "drops in time",
        "drops lost",
        "cells put out",
        "bases used",
        "bases closed",
        "planner status",
        "gap (%)",
        "planner time (s)",
    ]
    data = base64.b64encode(gif).decode("ascii")
    title = f"pyroswarm: {s['scenario']} with {s['planner']}, seed {s['seed']}"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;max-width:960px;margin:2em auto;color:#222}}
table{{border-collapse:collapse;margin-bottom:1em}}th,td{{border:1px solid #ccc;padding:3px 8px;text-align:left}}
th{{background:#f4f4f4}}#summary td:nth-child(3){{color:#555}}svg{{max-width:100%;height:auto}}
figure.map{{display:inline-block;margin:4px;width:300px}}figure.map img{{width:100%}}
figure.map figcaption{{font-size:12px;text-align:center}}
@page{{size:A4;margin:12mm}}
@media print{{body{{max-width:none;margin:0;font-size:10pt}}figure.map{{width:45%}}
figure,table,svg,img{{break-inside:avoid}}h1,h2,h3{{break-after:avoid}}#animation{{display:none}}}}</style></head><body>
<h1>{html.escape(title)}</h1>
{_briefing(ep, base, others) if ep.scenario is not None else ""}
<h2>All figures (summary.json)</h2>
<table id="summary"><tbody>
{chr(10).join(rows)}
</tbody></table>
{maps}
<h2>The fire</h2>
<p>At each slot's observation: cells burning, and every cell the fire has reached so far (burning,
burned out or put out by drones).</p>
{fire}
<h2>Predicted and actual next burn</h2>
<p>What the predictor expected the plan to leave burning or burned after the slot, against what the
engine then did, in value (ordinary cells count 1): both count cells burning or burned out, but not
cells put out, so they are not the fire chart's cells above. {html.escape(_miss_text(ep))}</p>
{pred}
<h2>Decisions per slot</h2>
<p>Every sortie, with its minutes and what became of its drop, is in sorties.csv.{html.escape(safe)}</p>
<table id="decisions"><thead><tr>{"".join(f"<th>{h}</th>" for h in heads)}</tr></thead><tbody>
{chr(10).join(_decision_rows(ep))}
</tbody></table>
<h2>Planner time per slot</h2>
{times}
<h2>Animation</h2>
<p>Each frame is one slot's observation (stamped with its slot and hours since detection), then the
end. The key is drawn under the frames: green unburned, red burning, brown burned out, blue put out,
grey non-fuel; white squares are bases, yellow lines the slot's sorties, magenta lines those whose
drop came after the slot ended; black outlines mark the cells worth more than an ordinary cell
(values at risk: {html.escape(_valued_text(ep))}).</p>
<img id="animation" alt="episode animation" onload="this.dataset.decodedWidth = this.naturalWidth"
 src="data:image/gif;base64,{data}">
</body></html>
"""


SORTIE_COLUMNS = (
    "slot",
    "drone",
    "base",
    "cell",
    "row",
    "col",
    "order",
    "depart_min",
    "drop_min",
    "return_min",
    "delivered",
    "cell_put_out",
    "reason",
)
# the file's header: which episode each row is of (so files of several runs join), and minutes named
# for what they count from
SORTIE_HEADER = (
    "scenario",
    "planner",
    "seed",
    *(f"{c}_from_slot_start" if c.endswith("_min") else c for c in SORTIE_COLUMNS),
)


def sorties_csv(ep: Episode) -> str:
    """Every planned sortie of the episode and what became of it (`pyroswarm.mission.env.SortieRecord`),
    each row led by the episode's scenario, planner and seed."""
    body = _records_csv(SORTIE_COLUMNS, [r for s in ep.slots for r in s.sorties], ".2f").splitlines()[1:]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SORTIE_HEADER)
    lead = [ep.summary["scenario"], ep.summary["planner"], ep.summary["seed"]]
    for row in csv.reader(body):
        w.writerow([*lead, *row])
    return buf.getvalue()


def no_drones(ep: Episode) -> Episode | None:
    """The counterfactual of `ep`: the same scenario and seed with nothing flying (no planner features
    computed: nothing reads them)."""
    if ep.scenario is None:
        return None
    from pyroswarm.mission.env import MissionEnv
    from pyroswarm.mission.episode import run_episode

    return run_episode(MissionEnv(ep.scenario, planner_features=False), "none", int(ep.summary["seed"]))


def write_run(
    out: Path, ep: Episode, grids: bool = False, inputs=(), base: Episode | None = None, others: tuple = ()
) -> None:
    """Write the run folder `out` whole (staged, then swapped in, `pyroswarm.outputs`: never over a
    folder pyroswarm did not write, nor over one of `inputs`); with `grids`, also the fire at each
    observation as Cell2Fire-style `Grids/Grids1/ForestGridNN.csv` (1 = burning, burned or put out).
    base: the no-drones episode the report compares with (`no_drones(ep)` when not given); others:
    episodes of other planners on the same scenario and seed, beside it in the report's headline."""
    from pyroswarm.jsonsafe import dumps

    frames = episode_frames(ep)
    gif = gif_bytes(ep, frames)
    if base is None and ep.summary["planner"] != "none":
        base = no_drones(ep)
    with staged_output(Path(out), inputs=inputs, command="run") as tmp:
        (tmp / "summary.json").write_text(dumps(ep.summary, indent=2) + "\n")
        (tmp / "slots.csv").write_text(slots_csv(ep))
        (tmp / "sorties.csv").write_text(sorties_csv(ep))
        from pyroswarm.report.geo import episode_geojson

        (tmp / "episode.geojson").write_text(dumps(episode_geojson(ep)) + "\n")
        from pyroswarm.report.geo import write_episode_rasters

        write_episode_rasters(tmp, ep)  # fire.tif, arrival.tif where rasterio is installed
        if ep.scenario is not None:
            from dataclasses import replace

            from pyroswarm.config import scenario_toml

            # the episode's seed and planner, so that `run --scenario` on this file flies it again
            general = replace(ep.scenario.general, seed=int(ep.summary["seed"]), planner=str(ep.summary["planner"]))
            (tmp / "scenario.toml").write_text(
                scenario_toml(
                    replace(ep.scenario, general=general), "the scenario of this run, with its seed and planner"
                )
            )
        (tmp / "episode.gif").write_bytes(gif)
        if grids:
            from pyroswarm.fire.engine import burned_mask
            from pyroswarm.fire.io import write_grids

            write_grids(tmp / "Grids" / "Grids1", burned_mask(ep.frames))
        (tmp / "report.html").write_text(report_html(ep, gif, base, frames, others))
