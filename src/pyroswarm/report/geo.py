"""episode.geojson: the bases, every sortie's flight line and the fire at each slot, in map coordinates.

Areas (the burning cells, the fire's perimeter, the footprint) are the union of their cells, built
with shapely: polygons of cells side by side that merely touched would be invalid by the OGC rules.

Where the landscape's coordinate system is known (Forest.prj next to Forest.asc, or a GeoTIFF's
own), the coordinates are WGS84 longitude and latitude, as RFC 7946 asks, through pyproj (an
optional extra: `pip install 'pyroswarm[geotiff]'`). Otherwise (a generated landscape, no .prj, or
no pyproj) they are the grid's own map units, metres east and north of the grid's lower-left corner
when it has no georeference; the file says which in its top-level "pyroswarm" member.

A .prj is either WKT (what GIS software writes today; pyproj reads it) or the older ArcInfo
"Projection TRANSVERSE / UTM" block that Cell2Fire's sample instances ship. pyproj does not read the
latter, so its few lines (projection, datum, zone or the transverse Mercator parameters) are turned
into a PROJ string here.
"""

from __future__ import annotations

import numpy as np

from pyroswarm.fire.engine import BURNED, BURNING, QUENCHED

_DATUMS = {"NAD83": "+datum=NAD83", "NAD27": "+datum=NAD27", "WGS84": "+datum=WGS84"}


def _arcinfo_proj(text: str) -> str | None:
    """A PROJ string for an ArcInfo .prj block (TRANSVERSE or UTM), None if it is not one."""
    lines = [l.split("/*")[0].strip() for l in text.splitlines()]
    head = {}
    for l in lines:
        parts = l.split(None, 1)
        if len(parts) == 2 and parts[0].isalpha():
            head[parts[0].lower()] = parts[1].strip()
    proj = head.get("projection", "").upper()
    datum = _DATUMS.get(head.get("datum", "").upper(), "+ellps=GRS80")
    if proj == "UTM" and head.get("zone", "").lstrip("-").isdigit():
        zone = int(head["zone"])
        return f"+proj=utm +zone={abs(zone)}{' +south' if zone < 0 else ''} {datum} +units=m +no_defs"
    start = next((k + 1 for k, l in enumerate(lines) if l.lower().startswith("parameters")), None)
    nums = [l for l in lines[start:] if l] if proj == "TRANSVERSE" and start is not None else []
    if len(nums) < 5:
        return None

    def dms(s: str) -> float:  # "-117  0  0.0": degrees, minutes, seconds; the sign is the degrees'
        d = [float(x) for x in s.split()]
        return (-1.0 if s.startswith("-") else 1.0) * (abs(d[0]) + sum(v / 60**k for k, v in enumerate(d[1:3], 1)))

    try:
        k0, lon0, lat0, x0, y0 = float(nums[0]), dms(nums[1]), dms(nums[2]), float(nums[3]), float(nums[4])
    except (ValueError, IndexError):
        return None
    return f"+proj=tmerc +lat_0={lat0} +lon_0={lon0} +k={k0} +x_0={x0} +y_0={y0} {datum} +units=m +no_defs"


def lonlat_transform(crs_text: str | None):
    """(function x, y -> lon, lat, note) for the landscape's coordinate system, or (None, why not)."""
    if not crs_text:
        return None, "the landscape has no coordinate system (no .prj): grid map units"
    try:
        import pyproj
    except ImportError:
        return None, (
            "the landscape's coordinate system is known but pyproj is not installed "
            "(pip install 'pyroswarm[geotiff]'): grid map units"
        )
    try:
        try:
            crs = pyproj.CRS.from_user_input(crs_text)
        except pyproj.exceptions.CRSError:
            proj = _arcinfo_proj(crs_text)
            if proj is None:
                raise
            crs = pyproj.CRS.from_proj4(proj)
        t = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    except pyproj.exceptions.CRSError as exc:
        return None, f"the landscape's .prj could not be read ({str(exc).splitlines()[0]}): grid map units"
    return t.transform, "WGS84 longitude, latitude (from the landscape's coordinate system)"


def _finite_corners(transform, x0: float, y0: float, width: float, height: float) -> bool:
    """Does `transform` map the grid's four corners (map units) to finite longitude, latitude?"""
    xs = np.array([x0, x0 + width, x0, x0 + width], dtype=float)
    ys = np.array([y0, y0, y0 + height, y0 + height], dtype=float)
    try:
        lon, lat = transform(xs, ys)
    except Exception:  # pyproj's errors for points it cannot take
        return False
    return bool(np.isfinite(lon).all() and np.isfinite(lat).all())


def episode_geojson(ep) -> dict:
    """The run's FeatureCollection (module docstring): a Point per base, a LineString per flown sortie
    (base to cell centre), and per slot a MultiPolygon of the burning cells at its observation and
    one of its perimeter (every cell the fire has reached: burning, burned or put out), plus the
    fire's footprint at the end; each the union of its cells, valid by the OGC rules."""
    lsc = ep.landscape
    rows, cols = ep.frames.shape[1:]
    cs = lsc.cell_size_m if lsc is not None else 100.0
    xll, yll = (lsc.xll, lsc.yll) if lsc is not None else (0.0, 0.0)
    transform, note = lonlat_transform(lsc.crs_text if lsc is not None else None)
    if transform is not None and not _finite_corners(transform, xll, yll, cols * cs, rows * cs):
        # pyproj gives inf for points outside a projection's domain (a .prj that does not fit the
        # grid's coordinates): the file would hold no usable coordinate, so grid units instead
        transform, note = (
            None,
            (
                "the landscape's coordinate system does not map the grid to longitude, "
                "latitude (points outside its domain): grid map units"
            ),
        )

    def xy(r: float, c: float) -> tuple[float, float]:
        """The map point at fractional grid position (row r from the top edge, column c from the left)."""
        return xll + c * cs, yll + (rows - r) * cs

    def point(r: float, c: float) -> list[float]:
        x, y = xy(r, c)
        if transform is not None:
            x, y = transform(x, y)
        return [round(float(x), 7 if transform is not None else 2), round(float(y), 7 if transform is not None else 2)]

    digits = 7 if transform is not None else 2

    def to_map(pts: np.ndarray) -> np.ndarray:
        """(col, row) grid positions [N, 2] -> map (or lon, lat) coordinates [N, 2], rounded."""
        x, y = xll + pts[:, 0] * cs, yll + (rows - pts[:, 1]) * cs
        if transform is not None:
            x, y = transform(x, y)
        return np.round(np.column_stack([x, y]), digits)

    def area(mask: np.ndarray) -> list:
        """MultiPolygon coordinates of the cells of `mask`: the cells' union (shapely), so polygons that
        share an edge are one and every ring is valid by the OGC rules (row strips side by side are not),
        exteriors counter-clockwise and holes clockwise as RFC 7946 asks."""
        import shapely
        from shapely.geometry import box
        from shapely.geometry.polygon import orient

        strips = []
        for r in range(rows):  # the row's runs of cells first: fewer boxes for the union
            run = np.flatnonzero(np.diff(np.concatenate([[0], mask[r].astype(np.int8), [0]])))
            strips += [box(c0, r, c1, r + 1) for c0, c1 in zip(run[::2], run[1::2], strict=True)]
        if not strips:
            return []
        merged = shapely.transform(shapely.union_all(strips), to_map)
        parts = list(merged.geoms) if hasattr(merged, "geoms") else [merged]
        out = []
        for p in parts:
            p = orient(p, sign=1.0)
            out.append(
                [[list(map(float, xy)) for xy in p.exterior.coords]]
                + [[list(map(float, xy)) for xy in h.coords] for h in p.interiors]
            )
        return out

    feats = []
    names = ep.scenario.bases if ep.scenario is not None else ()
    for k, (r, c) in enumerate(ep.base_rc):
        props = {"kind": "base", "row": int(r), "col": int(c)}
        if k < len(names):
            props.update(name=names[k].name, drones=names[k].drones)
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": point(r + 0.5, c + 0.5)},
                "properties": props,
            }
        )
    brc = {x.name: (r, c) for x, (r, c) in zip(names, ep.base_rc, strict=False)}  # base name -> row, col
    for s in ep.slots:
        frame = ep.frames[s.slot]
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "MultiPolygon", "coordinates": area(frame == BURNING)},
                "properties": {"kind": "fire", "slot": s.slot, "burning_cells": int(s.burning)},
            }
        )
        reached = (frame == BURNED) | (frame == BURNING) | (frame == QUENCHED)
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "MultiPolygon", "coordinates": area(reached)},
                "properties": {"kind": "perimeter", "slot": s.slot, "cells": int(reached.sum())},
            }
        )
        for x in s.sorties:
            if x.depart_min is None or x.base not in brc:
                continue
            br, bc = brc[x.base]
            feats.append(
                {
                    "type": "Feature",
                    "geometry": {
                        "type": "LineString",
                        "coordinates": [point(br + 0.5, bc + 0.5), point(x.row + 0.5, x.col + 0.5)],
                    },
                    "properties": {
                        "kind": "sortie",
                        "slot": x.slot,
                        "drone": x.drone,
                        "base": x.base,
                        "cell": x.cell,
                        "order": x.order,
                        "delivered": x.delivered,
                        "cell_put_out": x.cell_put_out,
                        "reason": x.reason,
                    },
                }
            )
    final = ep.frames[-1]
    feats.append(
        {
            "type": "Feature",
            "geometry": {
                "type": "MultiPolygon",
                "coordinates": area((final == BURNED) | (final == BURNING) | (final == QUENCHED)),
            },
            "properties": {"kind": "footprint", "slot": len(ep.slots)},
        }
    )
    return {
        "type": "FeatureCollection",
        "features": feats,
        "pyroswarm": {
            "coordinates": note,
            "cell_size_m": cs,
            "grid_lower_left": [xll, yll],
            "crs": lsc.crs_text if lsc is not None else None,
        },
    }


def raster_crs(crs_text: str | None):
    """The landscape's coordinate system as rasterio takes it (WKT, or an ArcInfo .prj through its
    PROJ string), or None where there is none or it cannot be read."""
    if not crs_text:
        return None
    from rasterio.crs import CRS
    from rasterio.errors import CRSError

    for text in (crs_text, _arcinfo_proj(crs_text)):
        if text:
            try:
                return CRS.from_user_input(text)
            except CRSError:
                continue
    return None


RASTERS = ("fire.tif", "arrival.tif")
ARRIVAL_NODATA = -1.0


def write_episode_rasters(out, ep) -> list[str]:
    """`fire.tif` (uint8, the cell states at the end: 0 unburned, 1 burning, 2 burned out, 3 put out,
    4 non-fuel) and `arrival.tif` (float32, minutes after detection at which the cell was first seen
    burning, slot by slot; -1 where the fire never came) for QGIS and other GIS tools, on the grid's
    own corner, cell size and coordinate system. Needs rasterio (the geotiff extra): without it
    nothing is written. Returns the names written."""
    try:
        import rasterio
        from rasterio.transform import from_origin
    except ImportError:
        return []
    lsc = ep.landscape
    frames = ep.frames
    rows, cols = frames.shape[1:]
    cs = lsc.cell_size_m if lsc is not None else 100.0
    xll, yll = (lsc.xll, lsc.yll) if lsc is not None else (0.0, 0.0)
    slot_minutes = ep.scenario.general.slot_minutes if ep.scenario is not None else 60.0
    reached = np.isin(frames, (BURNING, BURNED, QUENCHED))
    first = np.argmax(reached, axis=0)
    arrival = np.where(reached.any(axis=0), first * slot_minutes, ARRIVAL_NODATA).astype(np.float32)
    profile = {
        "driver": "GTiff",
        "height": rows,
        "width": cols,
        "count": 1,
        "crs": raster_crs(lsc.crs_text if lsc is not None else None),
        "transform": from_origin(xll, yll + rows * cs, cs, cs),
    }
    with rasterio.open(out / "fire.tif", "w", dtype="uint8", **profile) as dst:
        dst.write(frames[-1].astype(np.uint8), 1)
        dst.set_band_description(1, "cell state at the end: 0 unburned 1 burning 2 burned out 3 put out 4 non-fuel")
    with rasterio.open(out / "arrival.tif", "w", dtype="float32", nodata=ARRIVAL_NODATA, **profile) as dst:
        dst.write(arrival, 1)
        dst.set_band_description(1, "minutes after detection the cell was first seen burning")
    return list(RASTERS)
