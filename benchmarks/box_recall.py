"""Which signs the detector finds: the box recall of a detections table, per class and by size.

    python -m benchmarks.box_recall DETECTIONS SURVEY_DIR [DETECTIONS SURVEY_DIR ...] \\
        [--min-height 30] [--train WORLD ...] [--json OUT]

``DETECTIONS`` is what ``signhunter detect`` wrote for the world ``SURVEY_DIR`` (the cut is the
table's own). Every annotated box that is not an ignore region counts as found when a detection
of its frame matches it (IoU >= 0.5, one-to-one per frame:
:func:`signhunter.track.mot.truth_sign_ids`). Printed: the recall of each height bin, and of
each class over the boxes at least ``--min-height`` px tall, worst first, beside the number of
boxes of that class in the training worlds (``--train``: the folders a detector was trained on;
their annotations are counted, nothing is detected). Each world's line also gives its
detections on a box and off every box, and the GPS error of those on a box (to their sign's
annotated position). ``--json`` writes both tables.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HEIGHT_BINS = (0, 15, 20, 30, 50, 100, np.inf)  # px, right-closed


def found_flags(detections: pd.DataFrame, annotations: pd.DataFrame, ids) -> np.ndarray:
    """For each row of ``annotations``: whether a detection of its frame matched it. ``ids``:
    each detection's matched sign (:func:`signhunter.track.mot.truth_sign_ids`, None: none)."""
    found = {
        (str(seg), str(sign), int(frame))
        for seg, sign, frame in zip(detections["segment"], ids, detections["frame"], strict=True)
        if sign is not None
    }
    keys = zip(
        annotations["segment"].astype(str),
        annotations["sign_id"].astype(str),
        annotations["frame"].astype(int),
        strict=True,
    )
    return np.array([k in found for k in keys], dtype=bool)


def boxes_found(detections: pd.DataFrame, annotations: pd.DataFrame, ids) -> pd.DataFrame:
    """The annotated boxes that are not ignore regions: ``label``, ``height`` (px), ``found``
    (``ids`` as for :func:`found_flags`)."""
    from signhunter.io.boxsets import ignored

    out = pd.DataFrame(
        {
            "label": annotations["label"].astype(str).to_numpy(),
            "height": (annotations["y2"] - annotations["y1"]).to_numpy(np.float64),
            "found": found_flags(detections, annotations, ids),
        }
    )
    return out[~ignored(annotations)].reset_index(drop=True)


def detection_figures(detections: pd.DataFrame, annotations: pd.DataFrame, ids) -> dict:
    """The detections on a box (``ids``, as for :func:`found_flags`: IoU >= 0.5, one to one
    per frame) and off every box (ignore regions count as boxes here), and the great-circle
    distance (m) from each one on a box to its sign's annotated position: ``true``, ``false``,
    ``gps_mean_m``, ``gps_p90_m`` (None without positions)."""
    from signhunter.geo import haversine_m

    on = np.array([i is not None for i in ids], dtype=bool)
    out = {"true": int(on.sum()), "false": int((~on).sum()), "gps_mean_m": None, "gps_p90_m": None}
    if on.any() and {"lat", "lon"} <= set(detections.columns):
        signs = annotations.drop_duplicates(["segment", "sign_id"])
        where = {
            (str(g), str(i)): (la, lo)
            for g, i, la, lo in signs[["segment", "sign_id", "lat", "lon"]].itertuples(index=False)
        }
        d = detections[on]
        truth = np.array(
            [where[(str(g), str(i))] for g, i in zip(d["segment"], ids[on], strict=True)]
        )
        err = haversine_m(
            d["lat"].to_numpy(np.float64), d["lon"].to_numpy(np.float64), truth[:, 0], truth[:, 1]
        )
        err = err[np.isfinite(err)]
        if len(err):
            out["gps_mean_m"], out["gps_p90_m"] = float(err.mean()), float(np.percentile(err, 90))
    return out


def recall_table(boxes: pd.DataFrame, by: pd.Series) -> pd.DataFrame:
    """``recall`` and ``boxes`` of ``boxes`` grouped by ``by``, lowest recall first."""
    g = boxes["found"].groupby(by, observed=True)
    table = pd.DataFrame({"recall": g.mean(), "boxes": g.size()})
    return table.sort_values(["recall", "boxes"], ascending=[True, False])


def by_height(boxes: pd.DataFrame) -> pd.DataFrame:
    """:func:`recall_table` over :data:`HEIGHT_BINS`, in the bins' order."""
    bins = pd.cut(boxes["height"], HEIGHT_BINS, right=True)
    return recall_table(boxes, bins).sort_index()


def by_class(boxes: pd.DataFrame, min_height: float, trained=None) -> pd.DataFrame:
    """:func:`recall_table` per label of the boxes at least ``min_height`` px tall, with the
    count of each label in ``trained`` (a Series label -> boxes; 0 where a label is not in it)."""
    tall = boxes[boxes["height"] >= min_height]
    table = recall_table(tall, tall["label"])
    if trained is not None:
        table["trained_boxes"] = [int(trained.get(label, 0)) for label in table.index]
    return table


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("worlds", nargs="+", help="DETECTIONS SURVEY_DIR pairs")
    ap.add_argument("--min-height", type=float, default=30.0, help="px, for the class table")
    ap.add_argument("--train", type=Path, nargs="*", default=[], help="training world folders")
    ap.add_argument("--top", type=int, default=25, help="classes printed (worst first)")
    ap.add_argument("--json", type=Path, help="write both tables here")
    args = ap.parse_args(argv)
    if len(args.worlds) % 2:
        ap.error("give DETECTIONS SURVEY_DIR pairs")
    from signhunter.errors import SignhunterError
    from signhunter.io.boxsets import ignored
    from signhunter.io.segments import read_survey
    from signhunter.tables import read_table
    from signhunter.track.mot import truth_sign_ids

    parts, trained = [], None
    try:
        for dets_path, survey_dir in np.reshape(args.worlds, (-1, 2)):
            annotations = read_survey([Path(survey_dir)]).annotations
            detections = read_table(dets_path, "detections").reset_index(drop=True)
            ids = truth_sign_ids(detections, annotations)  # once: both tables read it
            parts.append(boxes_found(detections, annotations, ids))
            f = detection_figures(detections, annotations, ids)
            gps = (
                ""
                if f["gps_mean_m"] is None
                else f"; GPS error of those on a box mean {f['gps_mean_m']:.2f} m, "
                f"p90 {f['gps_p90_m']:.2f} m"
            )
            print(f"{survey_dir}: {f['true']} detections on a box, {f['false']} off{gps}")
        for world in args.train:  # one at a time: two worlds may both hold a seg_000
            a = read_survey([world]).annotations
            counts = a.loc[~ignored(a), "label"].astype(str).value_counts()
            trained = counts if trained is None else trained.add(counts, fill_value=0)
    except SignhunterError as e:  # a bad path, a corrupt file, another table
        print(f"error: {e}", file=sys.stderr)
        return 1
    boxes = pd.concat(parts, ignore_index=True)
    heights, classes = by_height(boxes), by_class(boxes, args.min_height, trained)
    print(f"{len(boxes)} boxes, recall {boxes['found'].mean():.3f}")
    print(heights.to_string(float_format="%.3f"))
    print(f"classes, boxes >= {args.min_height:g} px (worst first):")
    print(classes.head(args.top).to_string(float_format="%.3f"))
    if args.json:
        out = {
            "boxes": len(boxes),
            "recall": float(boxes["found"].mean()),
            "by_height": {str(k): v for k, v in heights.to_dict("index").items()},
            "by_class": classes.to_dict("index"),
        }
        args.json.write_text(json.dumps(out, indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
