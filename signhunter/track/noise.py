"""The detector's noise distribution, measured against annotations (paper, Methods, Similarity
Network, last paragraph), and sampled to turn annotations into realistic detections.

Measurement (:func:`measure_noise`): an annotation counts when exactly one detection of its
frame overlaps its box with IoU > 0.9 (an "obvious match"; two such detections make it
ambiguous and it is skipped). For each counted annotation we keep

* its range: forward metres of the sign from the camera (errors grow with it);
* the position error of the detection in the camera frame: ``d_forward``, ``d_left`` (m);
* the box change relative to the annotation's box: ``dx = (cx_d - cx_a) / w_a``,
  ``dy = (cy_d - cy_a) / h_a``, ``dw = w_d / w_a - 1``, ``dh = h_d / h_a - 1``;
* whether the classes agree, and a confusion count (true label -> predicted label).

Sampling (:meth:`NoiseModel.sample`) draws whole records (so the errors keep their joint
distribution) from those whose range falls in the same bin as the query's (:data:`RANGE_BINS`;
all records when that bin is empty). Note that the IoU > 0.9 rule selects well-localised boxes,
so the measured box change is an under-estimate; the position error is not filtered by it.

:func:`default_noise` is used when no detector is given: a parametric model, documented here,
sampled into records with a fixed seed so the same code path applies:

* ``d_forward ~ N(0, 0.3 + 0.05 * range)`` m, ``d_left ~ N(0, 0.2 + 0.02 * range)`` m
  (monocular depth error grows with range; the lateral error less so);
* ``dx, dy ~ N(0, 0.03)``, ``dw, dh ~ N(0, 0.05)``;
* class agreement 0.97, a wrong class drawn uniformly from the other classes;
* ranges uniform in 5-100 m (the synthetic world's span), 4000 records.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.boxes import box_iou
from signhunter.errors import InputError
from signhunter.geo import local_en_inverse
from signhunter.tables import atomic_write_text
from signhunter.track.features import to_camera_frame

NOISE_FORMAT_VERSION = 1
RANGE_BINS = (0.0, 10.0, 20.0, 40.0, 70.0, np.inf)
ERROR_COLUMNS = ("d_forward", "d_left", "dx", "dy", "dw", "dh")


@dataclass(frozen=True)
class NoiseModel:
    """Records of detector error (see module doc). ``error``: (n, 6) in :data:`ERROR_COLUMNS`."""

    range_m: np.ndarray
    error: np.ndarray
    class_agree: np.ndarray
    confusion: dict = field(default_factory=dict)
    source: str = "measured"
    n_annotations: int = 0

    def __post_init__(self):
        if len(self.range_m) == 0:
            raise InputError(
                "no annotation has exactly one detection at IoU > 0.9: cannot measure the "
                "detector's noise (is the detections table from the same images?)"
            )

    @property
    def n_matched(self) -> int:
        return len(self.range_m)

    @property
    def class_agreement(self) -> float:
        return float(np.mean(self.class_agree))

    def sample(self, rng: np.random.Generator, range_m) -> tuple[np.ndarray, np.ndarray]:
        """``(errors (k, 6), class_agree (k,))`` for signs at ranges ``range_m`` (k,)."""
        pick = self.pick(rng, range_m)
        return self.error[pick], self.class_agree[pick]

    def pick(self, rng: np.random.Generator, range_m) -> np.ndarray:
        """Indices of the records drawn for signs at ranges ``range_m`` (see the module doc)."""
        range_m = np.asarray(range_m, dtype=np.float64)
        bins = np.asarray(RANGE_BINS)
        query_bin = np.clip(np.searchsorted(bins, range_m, side="right") - 1, 0, len(bins) - 2)
        record_bin = np.clip(
            np.searchsorted(bins, self.range_m, side="right") - 1, 0, len(bins) - 2
        )
        pick = np.empty(len(range_m), dtype=np.int64)
        for b in np.unique(query_bin):
            want = np.flatnonzero(query_bin == b)
            pool = np.flatnonzero(record_bin == b)
            if len(pool) == 0:
                pool = np.arange(len(self.range_m))
            pick[want] = pool[rng.integers(0, len(pool), size=len(want))]
        return pick

    def wrong_label(self, rng: np.random.Generator, true_label: str, classes) -> str:
        """A predicted label other than ``true_label``: from the confusion row, else uniform."""
        row = {k: v for k, v in self.confusion.get(str(true_label), {}).items() if k != true_label}
        if row:
            names = sorted(row)
            p = np.array([row[k] for k in names], dtype=np.float64)
            return names[int(rng.choice(len(names), p=p / p.sum()))]
        others = [c for c in classes if c != true_label]
        return str(others[int(rng.integers(len(others)))]) if others else str(true_label)

    def summary(self) -> dict:
        """Figures for a report: counts, class agreement, median |error| per range bin."""
        out = {
            "source": self.source,
            "n_annotations": int(self.n_annotations),
            "n_matched": self.n_matched,
            "class_agreement": round(self.class_agreement, 4),
            "by_range": [],
        }
        for lo, hi in zip(RANGE_BINS[:-1], RANGE_BINS[1:], strict=True):
            m = (self.range_m >= lo) & (self.range_m < hi)
            if m.any():
                med = np.median(np.abs(self.error[m]), axis=0)
                out["by_range"].append(
                    {"range_m": [lo, None if np.isinf(hi) else hi], "n": int(m.sum())}
                    | {
                        f"median_abs_{c}": round(float(v), 4)
                        for c, v in zip(ERROR_COLUMNS, med, strict=True)
                    }
                )
        return out

    # ------------------------------------------------------------------ JSON
    def to_json(self) -> str:
        doc = {
            "format_version": NOISE_FORMAT_VERSION,
            "source": self.source,
            "n_annotations": int(self.n_annotations),
            "columns": ["range_m", *ERROR_COLUMNS, "class_agree"],
            "records": [
                [round(float(r), 4), *(round(float(v), 5) for v in e), bool(a)]
                for r, e, a in zip(self.range_m, self.error, self.class_agree, strict=True)
            ],
            "confusion": self.confusion,
        }
        return json.dumps(doc, sort_keys=True)

    def save(self, path) -> None:
        atomic_write_text(Path(path), self.to_json() + "\n")

    @classmethod
    def from_json(cls, text: str, source_name: str = "<noise>") -> NoiseModel:
        try:
            doc = json.loads(text)
            if doc.get("format_version") != NOISE_FORMAT_VERSION:
                raise InputError(
                    f"noise model format {doc.get('format_version')!r}, expected "
                    f"{NOISE_FORMAT_VERSION}",
                    source_name,
                )
            rec = np.asarray(doc["records"], dtype=np.float64).reshape(-1, 8)
            return cls(
                range_m=rec[:, 0],
                error=rec[:, 1:7],
                class_agree=rec[:, 7] > 0.5,
                confusion={
                    str(k): {str(a): int(b) for a, b in v.items()}
                    for k, v in doc.get("confusion", {}).items()
                },
                source=str(doc.get("source", "measured")),
                n_annotations=int(doc.get("n_annotations", len(rec))),
            )
        except (ValueError, KeyError, TypeError, AttributeError) as err:
            raise InputError(f"not a noise model JSON ({err})", source_name) from None

    @classmethod
    def load(cls, path) -> NoiseModel:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as err:
            raise InputError(f"cannot read the noise model ({err.strerror})", path) from None
        return cls.from_json(text, str(path))


def measure_noise(
    annotations: pd.DataFrame, detections: pd.DataFrame, iou_threshold: float = 0.9
) -> NoiseModel:
    """The detector's noise from ``annotations`` and ``detections`` of the same frames.

    Both are DataFrames with the declared columns (ANNOTATIONS, DETECTIONS); frames are matched
    on ``(segment, frame)``. Raises InputError when no annotation has a single obvious match.
    """
    det_groups = {k: g for k, g in detections.groupby(["segment", "frame"], sort=False)}
    rng_list, err_list, agree_list = [], [], []
    confusion: dict[str, dict[str, int]] = {}
    for key, ann in annotations.groupby(["segment", "frame"], sort=True):
        det = det_groups.get(key)
        if det is None or len(det) == 0:
            continue
        iou = box_iou(
            ann[["x1", "y1", "x2", "y2"]].to_numpy(), det[["x1", "y1", "x2", "y2"]].to_numpy()
        )
        hits = iou > iou_threshold
        for i in np.flatnonzero(hits.sum(axis=1) == 1):
            j = int(np.flatnonzero(hits[i])[0])
            a, d = ann.iloc[i], det.iloc[j]
            cam = (a["camera_lat"], a["camera_lon"], a["camera_heading"])
            fa, la = to_camera_frame(*cam, a["lat"], a["lon"])
            fd, ld = to_camera_frame(*cam, d["lat"], d["lon"])
            wa, ha = a["x2"] - a["x1"], a["y2"] - a["y1"]
            wd, hd = d["x2"] - d["x1"], d["y2"] - d["y1"]
            err_list.append(
                [
                    float(fd - fa),
                    float(ld - la),
                    float(((d["x1"] + d["x2"]) - (a["x1"] + a["x2"])) / 2 / wa),
                    float(((d["y1"] + d["y2"]) - (a["y1"] + a["y2"])) / 2 / ha),
                    float(wd / wa - 1.0),
                    float(hd / ha - 1.0),
                ]
            )
            rng_list.append(float(fa))
            agree = str(a["label"]) == str(d["label"])
            agree_list.append(agree)
            row = confusion.setdefault(str(a["label"]), {})
            row[str(d["label"])] = row.get(str(d["label"]), 0) + 1
    return NoiseModel(
        range_m=np.asarray(rng_list, dtype=np.float64),
        error=np.asarray(err_list, dtype=np.float64).reshape(-1, 6),
        class_agree=np.asarray(agree_list, dtype=bool),
        confusion=confusion,
        source="measured",
        n_annotations=len(annotations),
    )


def default_noise(n: int = 4000, seed: int = 0) -> NoiseModel:
    """The documented parametric noise (module doc), as ``n`` records drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(5.0, 100.0, n)
    err = np.stack(
        [
            rng.normal(0.0, 0.3 + 0.05 * r),
            rng.normal(0.0, 0.2 + 0.02 * r),
            rng.normal(0.0, 0.03, n),
            rng.normal(0.0, 0.03, n),
            rng.normal(0.0, 0.05, n),
            rng.normal(0.0, 0.05, n),
        ],
        axis=1,
    )
    agree = rng.random(n) < 0.97
    return NoiseModel(r, err, agree, {}, source="default", n_annotations=n)


def apply_noise(
    annotations: pd.DataFrame,
    noise: NoiseModel,
    rng: np.random.Generator,
    classes=None,
    persistent: float = 0.0,
) -> pd.DataFrame:
    """Detections made from annotations by drawing the detector's errors (oracle detections).

    ``persistent`` (0 to 1): the share of the position error's variance that belongs to the
    sign rather than to the frame. A real detector errs alike in every frame of one sign (its
    class's size, its box), so with ``persistent`` > 0 each ``(segment, sign_id)`` draws one
    record too, whose errors relative to its range are applied at every frame's range, and a
    detection's position error is ``sqrt(p) x persistent + sqrt(1 - p) x fresh``.

    Returns a DataFrame with every DETECTIONS column (``score`` 1, ``detection_id`` 0..n-1,
    ``forward_m``/``left_m`` the noisy offset, ``lat``/``lon`` the noisy position) and the
    annotation's extra columns kept (``sign_id``, ``assembly``, ``side``, ``width``, ``height``)
    as truth. ``classes``: labels a wrong class may take (default: the labels present).
    """
    ann = annotations.reset_index(drop=True)
    out = ann.copy()
    n = len(ann)
    if n == 0:
        out["detection_id"] = np.zeros(0, np.int64)
        for c in ("score", "forward_m", "left_m"):
            out[c] = np.zeros(0, np.float32)
        return out
    cam = (
        ann["camera_lat"].to_numpy(np.float64),
        ann["camera_lon"].to_numpy(np.float64),
        ann["camera_heading"].to_numpy(np.float64),
    )
    fwd, left = to_camera_frame(
        *cam, ann["lat"].to_numpy(np.float64), ann["lon"].to_numpy(np.float64)
    )
    err, agree = noise.sample(rng, fwd)
    if persistent > 0 and "sign_id" in ann.columns:
        keys = pd.MultiIndex.from_arrays([ann["segment"], ann["sign_id"]])
        codes, uniques = pd.factorize(keys)
        group_range = pd.Series(fwd).groupby(codes).median().to_numpy()
        own = noise.pick(rng, group_range)  # each sign's record, relative to its own range
        rel = noise.error[own, :2] / np.maximum(noise.range_m[own], 1.0)[:, None]
        err = err.copy()
        err[:, :2] = np.sqrt(1 - persistent) * err[:, :2] + np.sqrt(persistent) * (
            rel[codes] * np.maximum(fwd, 1.0)[:, None]
        )
    fwd2, left2 = fwd + err[:, 0], left + err[:, 1]
    th = np.radians(cam[2])
    east = fwd2 * np.sin(th) - left2 * np.cos(th)
    north = fwd2 * np.cos(th) + left2 * np.sin(th)
    lat, lon = local_en_inverse(cam[0], cam[1], east, north)
    box = ann[["x1", "y1", "x2", "y2"]].to_numpy(np.float64)
    w, h = box[:, 2] - box[:, 0], box[:, 3] - box[:, 1]
    cx = (box[:, 0] + box[:, 2]) / 2 + err[:, 2] * w
    cy = (box[:, 1] + box[:, 3]) / 2 + err[:, 3] * h
    w2, h2 = w * np.clip(1 + err[:, 4], 0.2, 5.0), h * np.clip(1 + err[:, 5], 0.2, 5.0)
    W = ann["width"].to_numpy(np.float64) if "width" in ann else np.full(n, np.inf)
    H = ann["height"].to_numpy(np.float64) if "height" in ann else np.full(n, np.inf)
    out["x1"] = np.clip(cx - w2 / 2, 0, W).astype(np.float32)
    out["x2"] = np.clip(cx + w2 / 2, 0, W).astype(np.float32)
    out["y1"] = np.clip(cy - h2 / 2, 0, H).astype(np.float32)
    out["y2"] = np.clip(cy + h2 / 2, 0, H).astype(np.float32)
    classes = sorted(set(map(str, ann["label"]))) if classes is None else list(classes)
    labels = ann["label"].astype(str).to_numpy(object).copy()
    for i in np.flatnonzero(~agree):
        labels[i] = noise.wrong_label(rng, labels[i], classes)
    out["label"] = labels
    out["lat"], out["lon"] = lat, lon
    out["forward_m"] = fwd2.astype(np.float32)
    out["left_m"] = left2.astype(np.float32)
    out["score"] = np.ones(n, np.float32)
    out["detection_id"] = np.arange(n, dtype=np.int64)
    return out
