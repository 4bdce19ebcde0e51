"""The report page: plain HTML with inline CSS, SVG figures and base64 frames; nothing external.

:func:`build_report` turns a :class:`~signhunter.report.data.RunData` into one self-contained
page. Every part shows what the run folder has and says what is missing instead of failing.
Counts come from ``metrics.json`` when it is there, else from ``matches.parquet`` (TP/FP/FN are
its outcome counts; the GPS errors the ``distance_m`` of its TP rows), else they are absent.
"""

from __future__ import annotations

import math
from html import escape

import numpy as np
import pandas as pd

from signhunter import __version__
from signhunter.report.changes_map import changes_section
from signhunter.report.config import ReportConfig
from signhunter.report.data import MATCHES_FILE, METRICS_FILE, RunData
from signhunter.report.figures import error_figure, per_class_figure
from signhunter.report.frames import BOX_COLOURS, detection_outcomes, render_frame
from signhunter.report.inventory import inventory_section
from signhunter.report.map import COLOURS, map_points, map_svg

METRIC_ROWS = (  # (key, row name, kind) of the end-to-end table, after the paper's Table
    ("tp", "True Positives", "count"),
    ("fn", "False Negatives", "count"),
    ("fp", "False Positives", "count"),
    ("precision", "Precision", "ratio"),
    ("recall", "Recall", "ratio"),
    ("f1", "F1", "ratio"),
    ("label_accuracy", "Label accuracy of TPs", "ratio"),
    ("error_mean_m", "Mean GPS Error (m)", "metres"),
    ("error_std_m", "STD GPS Error (m)", "metres"),
    ("error_median_m", "Median GPS Error (m)", "metres"),
    ("error_p90_m", "90th pct GPS Error (m)", "metres"),
)

OPTIONAL_KEYS = ("label_accuracy",)  # rows shown only when the metrics have them


def _css() -> str:
    """The page's style sheet (package data: report/style.css), inlined into the page."""
    from importlib.resources import files

    return files("signhunter.report").joinpath("style.css").read_text(encoding="utf-8")


def build_report(run: RunData, config: ReportConfig | None = None) -> str:
    """The whole page as a string (UTF-8 HTML). Deterministic: no clock, no randomness."""
    config = config or ReportConfig()
    counts, source = _overall(run)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width,initial-scale=1">',
        f"<title>{escape(config.title)}: {escape(run.run_dir.name)}</title>",
        f"<style>{_css()}</style></head><body>",
        f"<h1>{escape(config.title)}</h1>",
        f'<p class="meta">run folder <code>{escape(str(run.run_dir))}</code> · '
        f"signhunter {escape(__version__)}</p>",
        _inventory(run),
        _notes(run),
        "<h2>End-to-end performance</h2>",
        _counts_section(run, counts, source, config),
        "<h2>Per segment</h2>",
        _segments_section(run),
        "<h2>GPS error distribution</h2>",
        _errors_section(run, config),
        "<h2>Per class</h2>",
        _class_section(run),
        inventory_section(run.signs, run.metrics),
        "<h2>Map</h2>",
        _maps_section(run, config),
        changes_section(run.changes, run.changes_scores, config.map_width_px, config.map_height_px),
        "<h2>Frames</h2>",
        _frames_section(run, config),
        "</body></html>",
    ]
    return "\n".join(p for p in parts if p)


# --------------------------------------------------------------------------- numbers


def _overall(run: RunData) -> tuple[dict | None, str]:
    """The end-to-end metrics and where they came from ("" when there are none)."""
    if run.metrics is not None:
        return run.metrics, METRICS_FILE
    if run.matches is not None:
        return _from_matches(run.matches), MATCHES_FILE
    return None, ""


def _from_matches(matches: pd.DataFrame) -> dict:
    """Counts and TP error statistics from a matches table (when metrics.json is missing)."""
    out = {k: int((matches["outcome"] == k.upper()).sum()) for k in ("tp", "fp", "fn")}
    tp, fp, fn = out["tp"], out["fp"], out["fn"]
    out["precision"] = tp / (tp + fp) if tp + fp else None
    out["recall"] = tp / (tp + fn) if tp + fn else None
    out["f1"] = 2 * tp / (2 * tp + fp + fn) if tp else (0.0 if fp + fn else None)
    d = matches.loc[matches["outcome"] == "TP", "distance_m"].to_numpy(dtype=np.float64)
    d = d[np.isfinite(d)]
    stats = (d.mean(), d.std(), np.quantile(d, 0.5), np.quantile(d, 0.9)) if len(d) else [None] * 4
    for key, v in zip(
        ("error_mean_m", "error_std_m", "error_median_m", "error_p90_m"), stats, strict=True
    ):
        out[key] = None if v is None else float(v)
    return out


def _fmt(value, kind: str) -> str:
    if value is None or isinstance(value, bool):
        return "—"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return escape(str(value))
    if not math.isfinite(v):
        return "—"
    if kind == "count":
        return f"{int(round(v)):,}"
    return f"{v:.3f}" if kind == "ratio" else f"{v:.2f}"


# --------------------------------------------------------------------------- sections


def _inventory(run: RunData) -> str:
    signs = run.signs
    methods = ", ".join(sorted(set(map(str, signs["method"])))) or "—"
    items = [
        f"<li>{len(signs):,} predicted signs in {len(set(signs['segment'])):,} segments "
        f"(condense method: {escape(methods)})</li>"
    ]
    if run.detections is not None:
        d = run.detections
        n_frames = len(d.drop_duplicates(["segment", "frame"]))
        items.append(f"<li>{len(d):,} detections in {n_frames:,} frames</li>")
    if run.tracks is not None:
        items.append(f"<li>{run.tracks['track_id'].nunique():,} tracks</li>")
    if run.matches is not None:
        items.append(
            f"<li>{int(run.matches['truth_sign_id'].notna().sum()):,} truth signs "
            "matched against</li>"
        )
    return "<ul>" + "".join(items) + "</ul>"


def _notes(run: RunData) -> str:
    out = []
    if run.missing:
        names = ", ".join(f"<code>{escape(n)}</code>" for n in run.missing)
        out.append(
            f'<p class="note missing">Missing from the run folder: {names}. '
            "The parts that need them are left out.</p>"
        )
    if run.problems:
        lis = "".join(f"<li>{escape(p)}</li>" for p in run.problems)
        out.append(
            f'<div class="problem"><p>{len(run.problems)} item(s) could not be used:</p>'
            f"<ul>{lis}</ul></div>"
        )
    return "\n".join(out)


def _counts_section(run: RunData, counts: dict | None, source: str, config: ReportConfig) -> str:
    if counts is None:
        return (
            f'<p class="note">No truth: <code>{METRICS_FILE}</code> and '
            f"<code>{MATCHES_FILE}</code> are missing (run <code>signhunter evaluate</code>). "
            f"The run predicted {len(run.signs):,} signs.</p>"
        )
    rows = "".join(
        f'<tr><th>{name}</th><td class="{key}">{_fmt(counts.get(key), kind)}</td></tr>'
        for key, name, kind in METRIC_ROWS
        if key in counts or key not in OPTIONAL_KEYS
    )
    note = (
        ""
        if source == METRICS_FILE
        else (
            f'<p class="note">Computed from <code>{MATCHES_FILE}</code> '
            f"(<code>{METRICS_FILE}</code> is missing).</p>"
        )
    )
    return (
        f'<table class="end-to-end"><thead><tr><th>End-to-End Performance</th><th>all segments'
        f"</th></tr></thead><tbody>{rows}</tbody></table>{note}"
        f'<p class="meta">A true positive is a predicted sign matched one-to-one to a truth sign '
        f"within {_radius_text(run, config)}; GPS errors are the Haversine "
        f"distances of the true-positive pairs (R = 6,371 km). Source: <code>{source}</code>."
        "</p>"
    )


def _radius(run: RunData, config: ReportConfig) -> float:
    """The TP radius: evaluate's (``metrics.json`` ``radius_m``) if recorded, else the config's."""
    r = (run.metrics or {}).get("radius_m")
    ok = isinstance(r, (int, float)) and not isinstance(r, bool) and math.isfinite(r) and r > 0
    return float(r) if ok else config.match_radius_m


def _radius_text(run: RunData, config: ReportConfig) -> str:
    recorded = (run.metrics or {}).get("radius_m") is not None
    r = _radius(run, config)
    return f"{r:g} m" + ("" if recorded else " (the paper's radius; not recorded in the run)")


def _segments_section(run: RunData) -> str:
    per = (run.metrics or {}).get("per_segment")
    if per is None and run.matches is not None:
        per = {str(s): _from_matches(g) for s, g in run.matches.groupby("segment", sort=True)}
    predicted = run.signs.groupby("segment").size()
    segments = sorted(set(map(str, predicted.index)) | set(per or {}))
    if not segments:
        return "<p>No segments.</p>"
    cols = [
        ("tp", "TP", "count"),
        ("fn", "FN", "count"),
        ("fp", "FP", "count"),
        ("precision", "precision", "ratio"),
        ("recall", "recall", "ratio"),
        ("f1", "F1", "ratio"),
        ("error_mean_m", "mean err (m)", "metres"),
        ("error_median_m", "median err (m)", "metres"),
    ]
    if per is None:
        cols = []
    head = (
        "<tr><th>segment</th><th>predicted</th>"
        + "".join(f"<th>{n}</th>" for _, n, _ in cols)
        + "</tr>"
    )
    body = []
    for s in segments:
        m = (per or {}).get(s, {})
        cells = "".join(f"<td>{_fmt(m.get(k), kind)}</td>" for k, _, kind in cols)
        body.append(f"<tr><td>{escape(s)}</td><td>{int(predicted.get(s, 0)):,}</td>{cells}</tr>")
    note = (
        ""
        if per is not None
        else ('<p class="note">No per-segment truth (metrics and matches are missing).</p>')
    )
    return (
        f'<table class="per-segment"><thead>{head}</thead><tbody>{"".join(body)}</tbody>'
        f"</table>{note}"
    )


def _errors_section(run: RunData, config: ReportConfig) -> str:
    if run.matches is None:
        return (
            f'<p class="note">No GPS error distribution: <code>{MATCHES_FILE}</code> is '
            "missing.</p>"
        )
    d = run.matches.loc[run.matches["outcome"] == "TP", "distance_m"].to_numpy(dtype=np.float64)
    svg = error_figure(d, config.error_bin_m, _radius(run, config))
    return (
        f"<figure>{svg}<figcaption>Distribution of the GPS errors between each predicted "
        "sign marked as a true positive and its annotated sign (bars: fraction of pairs "
        f"per {config.error_bin_m:g} m bin; line: cumulative fraction; dashed: median and "
        "90th percentile), as in the paper's figure of geolocalization errors.</figcaption>"
        "</figure>"
    )


def _class_section(run: RunData) -> str:
    per = (run.metrics or {}).get("per_class")
    if not per:
        why = "has no per_class entry" if run.metrics is not None else "is missing"
        return f'<p class="note">No per-class figures: <code>{METRICS_FILE}</code> {why}.</p>'
    svg = per_class_figure(per)
    cols = [
        (k, n, kind)
        for k, n, kind in METRIC_ROWS
        if k not in OPTIONAL_KEYS or any(k in m for m in per.values())
    ]
    head = "<tr><th>class</th>" + "".join(f"<th>{n}</th>" for _, n, _ in cols) + "</tr>"
    body = "".join(
        f"<tr><td>{escape(str(label))}</td>"
        + "".join(f"<td>{_fmt(m.get(k), kind)}</td>" for k, _, kind in cols)
        + "</tr>"
        for label, m in sorted(per.items())
    )
    return (
        f"<figure>{svg}<figcaption>Per class (number of truth signs in brackets): mean GPS "
        "error of the true-positive pairs with one standard deviation, and recall. Hover a "
        "row for its counts.</figcaption></figure>"
        f'<details><summary>Per-class table</summary><table class="per-class"><thead>{head}'
        f"</thead><tbody>{body}</tbody></table></details>"
    )


def _legend() -> str:
    def key(colour, text, cls=""):
        style = f"border-color:{colour}" if cls else f"background:{colour}"
        return f'<span class="key {cls}" style="{style}"></span>{escape(text)}'

    return (
        '<p class="meta">'
        + key(COLOURS["TP"], "predicted, true positive")
        + key(COLOURS["FP"], "predicted, false positive")
        + key(COLOURS["unknown"], "predicted, no truth")
        + key(COLOURS["TP"], "truth, matched", "ring")
        + key(COLOURS["FN"], "truth, missed (FN)", "ring")
        + key(COLOURS["path"], "camera path")
        + "</p>"
    )


def _maps_section(run: RunData, config: ReportConfig) -> str:
    w, h = config.map_width_px, config.map_height_px
    note = (
        ""
        if run.matches is not None
        else (
            f'<p class="note">Only predicted signs: <code>{MATCHES_FILE}</code> is missing, so no '
            "truth signs or matches are drawn.</p>"
        )
    )
    all_pts = map_points(run.signs, run.matches, run.detections)
    out = [
        note,
        _legend(),
        f'<figure id="map-all">{map_svg(all_pts, w, h, "all segments")}'
        "<figcaption>All segments, in a local flat projection (metres east and north, north "
        "up); no map tiles. Hover a point or line for its label, ids and distance."
        "</figcaption></figure>",
    ]
    segments = run.segments
    if len(segments) > 1 and config.max_segment_maps > 0:
        size = run.signs.groupby("segment").size()
        order = sorted(segments, key=lambda s: (-int(size.get(s, 0)), s))
        shown = order[: config.max_segment_maps]
        for i, s in enumerate(shown):
            pts = map_points(run.signs, run.matches, run.detections, segment=s)
            out.append(
                f'<details class="segment-map"{" open" if i == 0 else ""}>'  # the largest open
                f"<summary>Segment {escape(s)}</summary>"
                f"<figure>{map_svg(pts, w, h, s)}</figure></details>"
            )
        if len(order) > len(shown):
            out.append(
                f'<p class="meta">{len(order) - len(shown)} more segment(s) not drawn '
                "on their own.</p>"
            )
    return "\n".join(x for x in out if x)


def _frames_section(run: RunData, config: ReportConfig) -> str:
    if config.n_frames == 0:
        return '<p class="meta">No frames asked for.</p>'
    located = run.detections if run.detections is not None else run.tracks
    if located is None:
        return (
            '<p class="note">No frames: <code>detections.parquet</code> (and '
            "<code>tracks.parquet</code>) are missing.</p>"
        )
    outcomes = detection_outcomes(run.tracks, run.signs, run.matches)
    legend = (
        '<p class="meta">'
        + "".join(
            f'<span class="key box" style="border-color:{css}"></span>{escape(name)}'
            for name, css in (
                ("detection of a TP sign", BOX_COLOURS["TP"][1]),
                ("detection of an FP sign", BOX_COLOURS["FP"][1]),
                ("detection, outcome unknown", BOX_COLOURS["unknown"][1]),
                ("truth box", BOX_COLOURS["truth"][1]),
            )
        )
        + "</p>"
    )
    figures = []
    for fr in run.frames:
        if fr.pixels is None:
            continue
        k = fr.key
        sel = (located["segment"].astype(str) == k.segment) & (
            located["image"].astype(str) == k.image
        )
        boxes = located[sel]
        truth = None
        if run.annotations is not None:
            a = run.annotations
            truth = a[(a["segment"].astype(str) == k.segment) & (a["image"].astype(str) == k.image)]
        uri, w, h = render_frame(
            fr.pixels, boxes, truth, outcomes, config.frame_width_px, config.jpeg_quality
        )
        n_truth = "" if truth is None else f", {len(truth)} truth boxes"
        figures.append(
            f'<figure class="frame"><img src="{uri}" width="{w}" height="{h}" '
            f'alt="{escape(k.segment)}/{escape(k.image)}"><figcaption>{escape(k.segment)} · '
            f"frame {k.frame} · <code>{escape(k.image)}</code> · {len(boxes)} detections"
            f"{n_truth}</figcaption></figure>"
        )
    if not figures:
        return '<p class="note">No frame could be shown (see the problems above).</p>'
    truth_note = (
        f'<p class="meta">Truth boxes from {escape(run.truth_source)}.</p>'
        if run.annotations is not None
        else '<p class="meta">No truth boxes: the run folder has no <code>annotations.parquet'
        "</code> and the segment folders hold no annotations.</p>"
    )
    return legend + truth_note + "\n".join(figures)
