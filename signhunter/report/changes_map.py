"""The report's "Changes" section: a year of a multi-year run against the year before.

Drawn when the run folder holds ``changes.parquet`` (:mod:`signhunter.changes.years` writes it
into the later year's folder), on the same offline map as the signs (local flat projection,
north up, a scale bar, no tiles; one map per road, as the roads of a survey can be kilometres
apart): an unchanged sign as a small grey dot, an added one as a green dot, a removed one as a
red ring with a cross at its old position, a moved one as an orange line from its old to its
new position ending in a dot, a replaced one as a purple square (hover: the old and new
label), an unsurveyed one (the other survey never had it in view) as a pale blue dot, an
unconfirmed one (the other survey detected it but mapped no sign there) as a pale orange dot. With
``changes.json`` (the scores against a synthetic world's truth) a table of precision and
recall per change type comes beside it.
"""

from __future__ import annotations

import json
from html import escape
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.changes.config import CHANGE_TYPES, NO_CLAIM, UNCONFIRMED, UNSURVEYED
from signhunter.errors import InputError
from signhunter.geo import local_en
from signhunter.report.figures import FONT
from signhunter.report.map import close_svg, fit_view, svg_circle

CHANGE_COLOURS = {
    "unchanged": "#9a9a9a",
    "added": "#2ca02c",
    "removed": "#d62728",
    "moved": "#ff7f0e",
    "replaced": "#9467bd",
    UNSURVEYED: "#c6dbef",  # one survey never had it in view: no change can be told
    UNCONFIRMED: "#fdd0a2",  # the other survey detected it but did not map it: no claim
}


def read_scores(path: Path) -> dict:
    """``changes.json``: a JSON object (its numbers may be null)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(f"not valid JSON change scores ({type(err).__name__})", path) from None
    if not isinstance(data, dict) or not isinstance(data.get("per_type", {}), dict):
        raise InputError("expected a JSON object of change scores", path)
    return data


def _title(r) -> str:
    old = f"{r.old_label} (old #{int(r.old_sign_id)})" if pd.notna(r.old_sign_id) else ""
    new = f"{r.new_label} (new #{int(r.new_sign_id)})" if pd.notna(r.new_sign_id) else ""
    text = f"{r.change}: " + " -> ".join(t for t in (old, new) if t)
    if pd.notna(r.distance_m):
        text += f", {r.distance_m:.1f} m"
    return text + f" [{r.segment}]"


def changes_svg(changes: pd.DataFrame, width: int = 960, height: int = 600) -> str:
    """One ``<svg>`` of a changes table (module docstring); an empty table says so."""
    head = (
        f'<svg class="map changes-map" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" role="img" aria-label="changes" style="{FONT};'
        'font-size:12px;background:#fbfbf8;border:1px solid #ccc">'
    )
    lat = np.concatenate([changes["old_lat"].dropna(), changes["new_lat"].dropna()])
    lon = np.concatenate([changes["old_lon"].dropna(), changes["new_lon"].dropna()])
    if len(lat) == 0:
        return head + '<text x="50%" y="50%" text-anchor="middle">no signs</text></svg>'
    lat0, lon0 = float(lat.mean()), float(lon.mean())
    e, n = local_en(lat0, lon0, lat, lon)
    e, n = np.atleast_1d(e), np.atleast_1d(n)
    scale, ce, cn = fit_view(e, n, width, height)

    def xy(la, lo):
        ee, nn = local_en(lat0, lon0, float(la), float(lo))
        return width / 2 + (float(ee) - ce) * scale, height / 2 - (float(nn) - cn) * scale

    out = [head]
    order = {"unchanged": 0, "moved": 1, "replaced": 2, "removed": 3, "added": 4}
    rows = changes.assign(_o=changes["change"].map(order).fillna(5)).sort_values("_o")
    for r in rows.itertuples(index=False):
        c, kind = CHANGE_COLOURS.get(str(r.change), "#555"), escape(str(r.change))
        t = f"<title>{escape(_title(r))}</title>"
        x, y = xy(r.lat, r.lon)  # the table's map position: the old one of a removed sign
        if r.change == "removed":
            out.append(
                f'<g class="change {kind}"><circle cx="{x:.1f}" cy="{y:.1f}" r="6" fill="none" '
                f'stroke="{c}" stroke-width="2"/><path d="M{x - 4:.1f},{y - 4:.1f} l8,8 '
                f'M{x - 4:.1f},{y + 4:.1f} l8,-8" stroke="{c}" stroke-width="2"/>{t}</g>'
            )
        elif r.change == "moved":
            x0, y0 = xy(r.old_lat, r.old_lon)
            out.append(
                f'<g class="change {kind}"><line x1="{x0:.1f}" y1="{y0:.1f}" x2="{x:.1f}" '
                f'y2="{y:.1f}" stroke="{c}" stroke-width="2"/><circle cx="{x0:.1f}" '
                f'cy="{y0:.1f}" r="3" fill="none" stroke="{c}"/><circle cx="{x:.1f}" '
                f'cy="{y:.1f}" r="4.5" fill="{c}"/>{t}</g>'
            )
        elif r.change == "replaced":
            out.append(
                f'<rect class="change {kind}" x="{x - 5:.1f}" y="{y - 5:.1f}" width="10" '
                f'height="10" fill="{c}" stroke="#fff" stroke-width="0.8">{t}</rect>'
            )
        else:
            radius = 3.0 if r.change == "unchanged" else 5.0
            out.append(svg_circle(f"change {r.change}", x, y, radius, c, "#fff", 0.8, _title(r)))
    return close_svg(out, width, height, scale)


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3f}"


def changes_section(
    changes: pd.DataFrame | None, scores: dict | None, width: int = 960, height: int = 600
) -> str:
    """The section's HTML; "" when the run has no changes table."""
    if changes is None:
        return ""
    meta = changes.attrs.get("signhunter", {})
    since = meta.get("old_year")
    title = f"Changes since {since}" if since is not None else "Changes since the last survey"
    counts = changes["change"].value_counts()
    legend = "".join(
        f'<span class="key" style="background:{CHANGE_COLOURS[k]}"></span>'
        f"{escape(k)} ({int(counts.get(k, 0))})"
        for k in (*CHANGE_TYPES, *NO_CLAIM)
        if k not in NO_CLAIM or counts.get(k, 0)
    )
    out = [f"<h2>{escape(title)}</h2>", f'<p class="meta">{legend}</p>']
    caption = (
        "<figcaption>Every sign of this survey and the one before, by its change: removed "
        "signs at their old position, moved ones with a line from the old position. Hover for "
        "labels, ids and the distance.</figcaption>"
    )
    roads = sorted(set(map(str, changes["segment"])))
    if len(roads) <= 1:
        out.append(
            f'<figure id="map-changes">{changes_svg(changes, width, height)}{caption}</figure>'
        )
    for i, road in enumerate(roads if len(roads) > 1 else []):  # roads can be km apart
        part = changes[changes["segment"].astype(str) == road]
        n = ", ".join(f"{int(v)} {k}" for k, v in part["change"].value_counts().items())
        out.append(
            f'<details class="changes-road"{" open" if i == 0 else ""}><summary>Road '
            f"{escape(road)} ({escape(n)})</summary><figure>{changes_svg(part, width, height)}"
            f"{caption}</figure></details>"
        )
    if scores and isinstance(scores.get("per_type"), dict):
        head = "".join(
            f"<th>{h}</th>"
            for h in ("change", "predicted", "right", "truth", "found", "precision", "recall")
        )
        body = "".join(
            f"<tr><td>{escape(k)}</td><td>{s.get('predicted', '-')}</td>"
            f"<td>{s.get('right', '-')}</td><td>{s.get('truth', '-')}</td>"
            f"<td>{s.get('found', '-')}</td><td>{_fmt(s.get('precision'))}</td>"
            f"<td>{_fmt(s.get('recall'))}</td></tr>"
            for k, s in scores["per_type"].items()
            if isinstance(s, dict)
        )
        out.append(
            f'<table class="changes-scores"><tr>{head}</tr>{body}</table>'
            '<p class="note">Against the synthetic world\'s truth (changes.json, '
            "signhunter evaluate-changes).</p>"
        )
    return "\n".join(out)
