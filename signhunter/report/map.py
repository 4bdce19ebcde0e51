"""An offline map of predicted and true signs as inline SVG: no tiles, scripts or fonts fetched.

Positions are projected onto a local flat frame (:func:`signhunter.geo.local_en`: metres east
and north of the mean of the points drawn), drawn with one scale on both axes, north up, with a
scale bar. What is drawn (colours in :data:`COLOURS`):

- each predicted sign (the ``signs`` table) as a filled dot, coloured by its outcome in
  ``matches`` (TP green, FP red; blue when there are no matches);
- each truth sign (the truth side of ``matches``) as a ring, green when matched, orange when
  missed (FN);
- a line from each predicted sign to its partner, coloured by the pair's outcome;
- the camera's path (the positions of the frames with detections), grey, when detections are
  given.

Hovering a dot, ring or line shows its label, ids, outcome and the distance (Haversine metres,
from ``matches.distance_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from html import escape

import numpy as np
import pandas as pd

from signhunter.geo import local_en
from signhunter.report.figures import FONT, nice_ticks

COLOURS = {
    "TP": "#2ca02c",
    "FP": "#d62728",
    "FN": "#ff7f0e",
    "unknown": "#1f77b4",
    "path": "#bbbbbb",
}
MIN_SPAN_M = 50.0  # a map of one sign still shows some ground around it


@dataclass(frozen=True)
class MapPoints:
    """What one map draws, in WGS84 degrees, with the outcome and hover text of each item."""

    pred: pd.DataFrame  # lat, lon, outcome, title
    truth: pd.DataFrame  # lat, lon, outcome, title
    lines: pd.DataFrame  # lat1, lon1, lat2, lon2, outcome, title
    path: list[np.ndarray]  # one (n, 2) lat/lon array per segment
    names: tuple[tuple[float, float, str], ...] = ()  # segment names: the map of all only


def map_points(
    signs: pd.DataFrame,
    matches: pd.DataFrame | None = None,
    detections: pd.DataFrame | None = None,
    segment: str | None = None,
) -> MapPoints:
    """Collect the items of one map: all segments, or only ``segment``."""
    if segment is not None:
        signs = signs[signs["segment"].astype(str) == segment]
        if matches is not None:
            matches = matches[matches["segment"].astype(str) == segment]
        if detections is not None:
            detections = detections[detections["segment"].astype(str) == segment]

    outcome: dict[tuple[str, int], pd.Series] = {}
    if matches is not None:
        for _, row in matches[matches["pred_sign_id"].notna()].iterrows():
            outcome[(str(row["segment"]), int(row["pred_sign_id"]))] = row
    pred_rows = []
    for r in signs.itertuples(index=False):
        m = outcome.get((str(r.segment), int(r.sign_id)))
        o = str(m["outcome"]) if m is not None else "unknown"
        title = f"predicted {r.label} · sign {r.sign_id} · {r.segment} · score {float(r.score):.2f}"
        title += f" · {int(r.n_detections)} detections"
        if m is not None:
            title += f" · {o}"
            if _finite(m["distance_m"]) and _finite(m["truth_lat"]):
                title += f" · {float(m['distance_m']):.2f} m to truth {m['truth_label']}"
        pred_rows.append((float(r.lat), float(r.lon), o, title))
    pred = pd.DataFrame(pred_rows, columns=["lat", "lon", "outcome", "title"])

    truth_rows, line_rows = [], []
    if matches is not None:
        seen = set()
        for _, m in matches.iterrows():
            has_truth = _finite(m["truth_lat"]) and _finite(m["truth_lon"])
            has_pred = _finite(m["pred_lat"]) and _finite(m["pred_lon"])
            o = str(m["outcome"])
            dist = f" · {float(m['distance_m']):.2f} m" if _finite(m["distance_m"]) else ""
            if has_truth:
                key = (str(m["segment"]), str(m["truth_sign_id"]))
                if key not in seen:
                    seen.add(key)
                    title = (
                        f"truth {m['truth_label']} · {m['truth_sign_id']} · {m['segment']} · {o}"
                    )
                    if has_pred and o == "TP":
                        title += f"{dist} from predicted sign {_id(m['pred_sign_id'])}"
                    truth_rows.append((float(m["truth_lat"]), float(m["truth_lon"]), o, title))
            if has_truth and has_pred and _finite(m["pred_sign_id"]):
                key = (str(m["segment"]), int(m["pred_sign_id"]), str(m["truth_sign_id"]))
                if key not in seen:
                    seen.add(key)
                    title = (
                        f"{o}: predicted {m['pred_label']} (sign {_id(m['pred_sign_id'])}) - "
                        f"truth {m['truth_label']} ({m['truth_sign_id']}){dist}"
                    )
                    line_rows.append(
                        (
                            float(m["pred_lat"]),
                            float(m["pred_lon"]),
                            float(m["truth_lat"]),
                            float(m["truth_lon"]),
                            o,
                            title,
                        )
                    )
    truth = pd.DataFrame(truth_rows, columns=["lat", "lon", "outcome", "title"])
    lines = pd.DataFrame(line_rows, columns=["lat1", "lon1", "lat2", "lon2", "outcome", "title"])

    path = []
    if detections is not None and not detections.empty:
        cams = detections.drop_duplicates(["segment", "frame"]).sort_values(["segment", "frame"])
        for _, g in cams.groupby("segment", sort=True):
            path.append(g[["camera_lat", "camera_lon"]].to_numpy(dtype=np.float64))
    names = []
    if segment is None and signs["segment"].nunique() > 1:
        for seg, g in signs.groupby("segment", sort=True):
            names.append((float(g["lat"].max()), float(g["lon"].mean()), str(seg)))
    return MapPoints(pred, truth, lines, path, tuple(names))


def map_svg(points: MapPoints, width: int = 960, height: int = 600, title: str = "") -> str:
    """Draw :class:`MapPoints` as one ``<svg>``; an empty map says so."""
    lat = np.concatenate([points.pred["lat"], points.truth["lat"]] + [p[:, 0] for p in points.path])
    lon = np.concatenate([points.pred["lon"], points.truth["lon"]] + [p[:, 1] for p in points.path])
    head = (
        f'<svg class="map" width="{width}" height="{height}" viewBox="0 0 {width} {height}" '
        f'role="img" aria-label="{escape(title or "map")}" style="{FONT};font-size:12px;'
        f'background:#fbfbf8;border:1px solid #ccc">'
    )
    if len(lat) == 0:
        return head + _text(width / 2, height / 2, "nothing to draw", "#888") + "</svg>"
    lat0, lon0 = float(np.mean(lat)), float(np.mean(lon))

    def en(la, lo):
        return local_en(
            lat0, lon0, np.asarray(la, dtype=np.float64), np.asarray(lo, dtype=np.float64)
        )

    e, n = en(lat, lon)
    scale, ce, cn = fit_view(e, n, width, height)

    def xy(la, lo):
        ee, nn = en(la, lo)
        return width / 2 + (ee - ce) * scale, height / 2 - (nn - cn) * scale  # north up

    out = [head]
    for p in points.path:
        x, y = xy(p[:, 0], p[:, 1])
        pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(x, y, strict=True))
        out.append(
            f'<polyline class="camera-path" points="{pts}" fill="none" '
            f'stroke="{COLOURS["path"]}" stroke-width="3" stroke-linejoin="round">'
            "<title>camera path (frames with detections)</title></polyline>"
        )
    if not points.lines.empty:
        x1, y1 = xy(points.lines["lat1"], points.lines["lon1"])
        x2, y2 = xy(points.lines["lat2"], points.lines["lon2"])
        for a, b, c, d, o, t in zip(
            x1, y1, x2, y2, points.lines["outcome"], points.lines["title"], strict=True
        ):
            out.append(
                f'<line class="match {escape(o)}" x1="{a:.1f}" y1="{b:.1f}" x2="{c:.1f}" '
                f'y2="{d:.1f}" stroke="{COLOURS.get(o, "#555")}" stroke-width="1.5">'
                f"<title>{escape(t)}</title></line>"
            )
    if not points.truth.empty:
        x, y = xy(points.truth["lat"], points.truth["lon"])
        for a, b, o, t in zip(x, y, points.truth["outcome"], points.truth["title"], strict=True):
            ring = COLOURS.get(o, "#555")
            out.append(svg_circle(f"truth {o}", a, b, 6, "none", ring, 2, t))
    if not points.pred.empty:
        x, y = xy(points.pred["lat"], points.pred["lon"])
        for a, b, o, t in zip(x, y, points.pred["outcome"], points.pred["title"], strict=True):
            dot = COLOURS.get(o, COLOURS["unknown"])
            out.append(svg_circle(f"pred {o}", a, b, 3.5, dot, "#fff", 0.8, t))
    for la, lo, name in points.names:
        x, y = xy(la, lo)
        out.append(
            f'<text class="segment-name" x="{float(x):.1f}" y="{float(y) - 12:.1f}" '
            f'text-anchor="middle" fill="#555">{escape(name)}</text>'
        )
    return close_svg(out, width, height, scale)


def svg_circle(cls: str, x, y, r, fill: str, stroke: str, stroke_width, title: str) -> str:
    """One mark of a map: a ``<circle>`` of class ``cls`` whose hover text is ``title``."""
    return (
        f'<circle class="{escape(cls)}" cx="{x:.1f}" cy="{y:.1f}" r="{r}" fill="{fill}" '
        f'stroke="{stroke}" stroke-width="{stroke_width}"><title>{escape(title)}</title></circle>'
    )


def fit_view(e, n, width: int, height: int, pad: int = 24):
    """``(scale, ce, cn)`` of the points at local east / north ``e``, ``n`` (metres) drawn on a
    ``width`` x ``height`` map: px per metre fitting them (at least :data:`MIN_SPAN_M` across)
    inside ``pad``, and their centre."""
    span_e = max(float(e.max() - e.min()), MIN_SPAN_M)
    span_n = max(float(n.max() - n.min()), MIN_SPAN_M)
    scale = min((width - 2 * pad) / span_e, (height - 2 * pad) / span_n)  # px per metre
    return scale, (e.max() + e.min()) / 2, (n.max() + n.min()) / 2


def close_svg(out: list[str], width: int, height: int, scale: float) -> str:
    """A map's drawn parts with its scale bar and north arrow, closed: one ``<svg>`` string."""
    return "".join([*out, _scale_bar(width, height, scale), _north(width), "</svg>"])


def _scale_bar(width: int, height: int, scale: float) -> str:
    target = (width / 5) / scale  # metres
    length = nice_ticks(target, 1)[-1]
    if length * scale > width / 3:
        length = nice_ticks(target / 2, 1)[-1]
    px = length * scale
    x0, y0 = 16, height - 16
    label = f"{length:g} m" if length < 1000 else f"{length / 1000:g} km"
    return (
        f'<g class="scale"><line x1="{x0}" y1="{y0}" x2="{x0 + px:.1f}" y2="{y0}" '
        f'stroke="#333" stroke-width="2"/><line x1="{x0}" y1="{y0 - 4}" x2="{x0}" y2="{y0 + 2}" '
        f'stroke="#333"/><line x1="{x0 + px:.1f}" y1="{y0 - 4}" x2="{x0 + px:.1f}" '
        f'y2="{y0 + 2}" stroke="#333"/>' + _text(x0 + px / 2, y0 - 6, label, "#333") + "</g>"
    )


def _north(width: int) -> str:
    x, y = width - 22, 16
    return (
        f'<g class="north"><path d="M{x},{y} l6,16 l-6,-4 l-6,4 z" fill="#333"/>'
        + _text(x, y + 30, "N", "#333")
        + "</g>"
    )


def _text(x, y, s, fill) -> str:
    return (
        f'<text x="{x:.1f}" y="{y:.1f}" text-anchor="middle" fill="{fill}">{escape(str(s))}</text>'
    )


def _finite(v) -> bool:
    try:
        return v is not None and math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


def _id(v) -> str:
    return str(int(v)) if _finite(v) else "?"
