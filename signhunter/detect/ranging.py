"""Range from apparent size: a pinhole prior on the offsets, fitted from annotations.

A sign of physical height ``H`` metres at forward distance ``Z`` metres appears ``h = f H / Z``
pixels tall (``f`` the focal length in pixels), and its box centre column ``u`` fixes its bearing:
``left = (c_x - u) Z / f`` with ``c_x`` the image centre. Neither ``f`` nor ``H`` has to be known:
for each class the product ``K = h Z = f H`` is the same for every annotation of that class (traffic
signs come in standard sizes: MUTCD 2009 Table 2B-1 and its kin), so :func:`fit_range_model`
takes ``K`` per class as the median of ``h Z`` over annotations whose true position is known
(``Z`` and ``left`` through the inverse transform of the camera pose) and ``1 / f`` as the least-
squares slope of ``left / Z`` on ``c_x - u`` (the noisy ``left`` on the response side, so the
slope is unbiased by the camera's GPS error). A class with fewer than ``min_count`` annotations
takes the median over all classes, which the ``spread`` records.

Why it helps (docs/detector.md, "Range from apparent size"): the GPS subnet regresses metres from
features that know a box's appearance and image position but must learn scale from data; a far
sign is a few pixels tall and the network's forward error grows to metres, while the box height
of the same sign, through ``K``, gives a relative range error of ``dh / h`` (one pixel in twenty is
5 %). :func:`fuse_offsets` combines the two by inverse variance: each estimate's forward error is
modelled as proportional to ``Z`` (``rel_sigma_size`` from the box height, ``rel_sigma_network``
for the subnet), the lateral offset follows the fused range along the box's bearing ray.

Input contract: boxes ``(N, 4)`` as ``x1, y1, x2, y2`` pixel edges of images ``width`` pixels
wide and ``height`` tall; labels the class strings of the detections table. A box that touches
the image's top or bottom edge has a cut height and keeps the network's offset.

The model is a small JSON file (``range.json`` in the detector's folder; kind ``range`` of
signhunter's one model format, :mod:`signhunter.modelio`), read without unpickling anything;
:func:`read_range_model` names the file in every error.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.errors import ConfigError, ModelError
from signhunter.modelio import read_header, write_header

KIND = "range"  # its header's kind (signhunter.modelio)
RANGE_FILE = "range.json"
OFFSET_SOURCES = ("auto", "network", "size", "fused")
EDGE_PX = 2.0  # a box within this many pixels of the top or bottom edge has a cut height


@dataclass(frozen=True)
class RangeConfig:
    """How :func:`fit_range_model` fits and :func:`fuse_offsets` weighs the size prior."""

    min_count: int = 8  # annotations a class needs for its own K
    min_height_px: float = 6.0  # boxes smaller than this are too coarse to fit K from
    min_forward_m: float = 3.0
    min_column_px: float = 60.0  # |c_x - u| below this says little about the focal length
    rel_sigma_network: float = 0.15  # forward error of the GPS subnet, as a fraction of Z
    rel_sigma_height: float = 0.15  # box-height error of the detector, as a fraction of h
    height_bias: float = 0.0  # log(h_det / h_truth): the detector's boxes are this much taller

    def validate(self) -> RangeConfig:
        if self.min_count < 1:
            raise ConfigError(f"min_count must be >= 1, got {self.min_count}")
        for name in ("min_height_px", "min_forward_m", "min_column_px"):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("rel_sigma_network", "rel_sigma_height"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        return self


@dataclass(frozen=True)
class RangeModel:
    """``K`` (pixel-metres) per class, the fallback ``K`` for any other class, and ``f`` (px).

    ``spread`` is each class's relative scatter of ``h Z`` about its ``K`` (median absolute
    deviation over the median): the size prior's own error for a perfect box; ``counts`` the
    annotations each ``K`` was fitted from.
    """

    k: dict[str, float]
    k_default: float
    focal_px: float
    spread: dict[str, float] = field(default_factory=dict)
    spread_default: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)
    config: RangeConfig = RangeConfig()
    # the focal length (px) of the camera the frames it was fitted on were taken with, where
    # known exactly (the size prior's pixels, signhunter.detect.camera_offsets); None: the
    # fitted ``focal_px`` stands for it
    camera_focal_px: float | None = None

    @property
    def reference_focal_px(self) -> float:
        """The focal length ``K`` is in pixels of: the camera's where known, else the fit's."""
        return self.camera_focal_px if self.camera_focal_px is not None else self.focal_px

    def __post_init__(self):
        values = [self.k_default, self.focal_px, *self.k.values()]
        if not all(math.isfinite(v) and v > 0 for v in values):
            raise ConfigError("range model: K and the focal length must be finite and > 0")

    def k_of(self, labels) -> np.ndarray:
        return np.array([self.k.get(str(c), self.k_default) for c in labels], np.float64)

    def spread_of(self, labels) -> np.ndarray:
        return np.array([self.spread.get(str(c), self.spread_default) for c in labels], np.float64)

    def size_offsets(self, boxes: np.ndarray, labels, width) -> tuple[np.ndarray, np.ndarray]:
        """``(forward_m, left_m)`` from box height and centre column alone."""
        boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
        h = np.maximum(boxes[:, 3] - boxes[:, 1], 1.0) * np.exp(-self.config.height_bias)
        forward = self.k_of(labels) / h
        u = 0.5 * (boxes[:, 0] + boxes[:, 2])
        left = (0.5 * np.asarray(width, np.float64) - u) * forward / self.focal_px
        return forward, left


def _offsets_of(ann: pd.DataFrame, transform: str) -> tuple[np.ndarray, np.ndarray]:
    from signhunter.geo import CAMERA_POSE, float_columns, position_to_offset

    f, left = position_to_offset(*float_columns(ann, *CAMERA_POSE, "lat", "lon"), method=transform)
    return np.asarray(f, np.float64), np.asarray(left, np.float64)


def fit_range_model(
    annotations: pd.DataFrame, config: RangeConfig = RangeConfig(), transform: str = "spherical"
) -> RangeModel:
    """Fit ``K`` per class and ``f`` from an ANNOTATIONS table (see the module docstring).

    Uses the annotations with a camera pose and a true position whose box is whole (not cut by
    any image edge), at least ``min_height_px`` tall and ``min_forward_m`` ahead. Raises
    ConfigError when fewer than two such annotations remain.
    """
    config = config.validate()
    need = ["camera_lat", "camera_lon", "camera_heading", "lat", "lon", "x1", "y1", "x2", "y2"]
    a = annotations.dropna(subset=need)
    forward, left = _offsets_of(a, transform)
    h = (a["y2"] - a["y1"]).to_numpy(np.float64)
    u = 0.5 * (a["x1"] + a["x2"]).to_numpy(np.float64)
    w = a["width"].to_numpy(np.float64)
    hh = a["height"].to_numpy(np.float64)
    whole = (
        (a["x1"].to_numpy() > EDGE_PX)
        & (a["y1"].to_numpy() > EDGE_PX)
        & (a["x2"].to_numpy() < w - EDGE_PX)
        & (a["y2"].to_numpy() < hh - EDGE_PX)
    )
    ok = whole & (h >= config.min_height_px) & (forward >= config.min_forward_m)
    if ok.sum() < 2:
        raise ConfigError(
            f"range model: {int(ok.sum())} usable annotations (whole boxes at least "
            f"{config.min_height_px:g} px tall, {config.min_forward_m:g} m ahead); expected >= 2"
        )
    labels = a["label"].astype(str).to_numpy()[ok]
    prod = (h * forward)[ok]
    k_all = float(np.median(prod))
    spread_all = float(np.median(np.abs(prod - k_all)) / k_all)
    k, spread, counts = {}, {}, {}
    for c in np.unique(labels):
        p = prod[labels == c]
        counts[str(c)] = int(len(p))
        if len(p) >= config.min_count:
            kc = float(np.median(p))
            k[str(c)] = kc
            spread[str(c)] = float(np.median(np.abs(p - kc)) / kc)
    # left / Z = (c_x - u) / f: the slope 1/f by least squares through the origin, on columns
    # far enough from the centre to carry the bearing
    col = (0.5 * w - u)[ok]
    ratio = (left / forward)[ok]
    far = np.abs(col) >= config.min_column_px
    if far.sum() < 2 or not np.sum(col[far] * ratio[far]) > 0:
        raise ConfigError("range model: too few off-centre annotations to fit the focal length")
    focal = float(np.sum(col[far] ** 2) / np.sum(col[far] * ratio[far]))
    return RangeModel(k, k_all, focal, spread, spread_all, counts, config)


def _matched(detections: pd.DataFrame, annotations: pd.DataFrame, iou_min: float):
    """``(detection rows, annotation rows)`` index arrays: each detection paired with the
    unused annotation of its image it overlaps most (IoU >= ``iou_min``), by score, any class."""
    from signhunter.detect.evaluation import greedy_matches

    det_idx, ann_idx = [], []
    cols = ["x1", "y1", "x2", "y2"]
    groups = {k: g for k, g in annotations.groupby(["segment", "image"], sort=False)}
    for key, dg in detections.groupby(["segment", "image"], sort=False):
        tg = groups.get(key)
        if tg is None:
            continue
        dg = dg.sort_values("score", ascending=False, kind="stable")
        for i, j in greedy_matches(dg[cols].to_numpy(), tg[cols].to_numpy(), iou_min):
            det_idx.append(dg.index[i])
            ann_idx.append(tg.index[j])
    return np.asarray(det_idx, dtype=np.int64), np.asarray(ann_idx, dtype=np.int64)


@dataclass(frozen=True)
class RangeNoise:
    """What :func:`measure_range_noise` found on one detector's network offsets."""

    n: int
    rel_sigma_network: float
    rel_sigma_height: float
    height_bias: float


def measure_range_noise(
    detections: pd.DataFrame,
    annotations: pd.DataFrame,
    transform: str = "spherical",
    iou_min: float = 0.5,
) -> RangeNoise:
    """The two error scales :func:`fuse_offsets` weighs by, measured on a detector's
    detections (with the GPS subnet's own offsets, ``detect --offsets network``) of annotated
    segments it was not trained on.

    Each detection is paired with the annotation it overlaps most (IoU >= ``iou_min``, any
    class); ``rel_sigma_network`` is the robust standard deviation (1.4826 x the median absolute
    value, bias included) of ``log(forward_net / Z)``, ``Z`` the annotation's true range;
    ``height_bias`` the median of ``log(h_det / h_truth)`` (the size prior divides it out) and
    ``rel_sigma_height`` its robust standard deviation about that median (relative: the box
    regression's error grows with the box). Raises ConfigError with fewer than 10 pairs.
    """
    a = annotations.dropna(subset=["lat", "lon", "camera_lat", "camera_lon", "camera_heading"])
    d_idx, a_idx = _matched(detections, a, iou_min)
    if len(d_idx) < 10:
        raise ConfigError(
            f"range noise: {len(d_idx)} detections overlap an annotation at IoU >= {iou_min}; "
            "expected >= 10 (detections of other segments, or of another model?)"
        )
    d, t = detections.loc[d_idx], a.loc[a_idx]
    z, _ = _offsets_of(t, transform)
    fwd = d["forward_m"].to_numpy(np.float64)
    ok = (z > 0.5) & (fwd > 0.5)
    rel = np.log(fwd[ok] / z[ok])
    hd = np.maximum((d["y2"] - d["y1"]).to_numpy(np.float64), 1.0)
    ht = np.maximum((t["y2"] - t["y1"]).to_numpy(np.float64), 1.0)
    dh = np.log(hd / ht)
    robust = 1.4826
    bias = float(np.median(dh))
    return RangeNoise(
        n=int(len(d_idx)),
        rel_sigma_network=max(float(robust * np.median(np.abs(rel))), 1e-3),
        rel_sigma_height=max(float(robust * np.median(np.abs(dh - bias))), 1e-3),
        height_bias=bias,
    )


def fused_range(
    model: RangeModel, labels, fwd_size, fwd_net, rel_sigma_network: float | None = None
) -> np.ndarray:
    """The size prior's range ``fwd_size`` and the network's ``fwd_net`` averaged in log range
    by inverse variance (see :func:`fuse_offsets`); ``rel_sigma_network`` overrides the
    model's."""
    cfg = model.config
    rel_size = np.hypot(model.spread_of(labels), cfg.rel_sigma_height)
    w_size = 1.0 / rel_size**2
    w_net = 1.0 / (cfg.rel_sigma_network if rel_sigma_network is None else rel_sigma_network) ** 2
    # weights on log-range: both errors are relative, so they average in log space
    log_z = (w_size * np.log(fwd_size) + w_net * np.log(np.maximum(fwd_net, 0.5))) / (
        w_size + w_net
    )
    return np.exp(log_z)


def fuse_offsets(
    model: RangeModel,
    boxes: np.ndarray,
    labels,
    width,
    height,
    forward_m: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The network's range fused with the size prior's, by inverse variance; the bearing
    from the box column.

    Forward errors, both proportional to the range ``Z``: size prior
    ``Z * sqrt(spread_c^2 + rel_sigma_height^2)`` (the class's own scatter of sizes, and the
    detector's relative box height error), network ``Z * rel_sigma_network``; being relative,
    they are averaged in log range. The lateral offset is the fused range times the bearing of
    the box centre column (``(c_x - u) / f``): the pinhole's bearing is exact up to the camera's
    heading error, while the shipped GPS subnet's ``left_m`` was measured 7 degrees off
    (docs/detector.md), so its ``left_m`` is not an input. A box cut by the top or bottom edge
    keeps the network's range (its height says nothing).
    """
    boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
    fwd_net = np.asarray(forward_m, np.float64)
    fwd_size, left_size = model.size_offsets(boxes, labels, width)
    cut = (boxes[:, 1] <= EDGE_PX) | (boxes[:, 3] >= np.asarray(height, np.float64) - EDGE_PX)
    out_f = np.where(cut, np.maximum(fwd_net, 0.5), fused_range(model, labels, fwd_size, fwd_net))
    # the bearing from the box centre column, whatever the range came from
    return out_f, (left_size / fwd_size) * out_f


def save_range_model(model: RangeModel, path: str | Path, provenance: dict | None = None) -> Path:
    """Write ``range.json`` (a folder gets the file inside it); atomic."""
    path = Path(path)
    if path.is_dir() or path.suffix != ".json":
        path = path / RANGE_FILE
    return write_header(path, KIND, {"model": asdict(model)}, provenance)


def read_range_model(path: str | Path) -> RangeModel:
    """A :class:`RangeModel` from ``range.json`` (or a folder holding it); ModelError naming
    the file for anything that is not one."""
    path = Path(path)
    if path.is_dir():
        path = path / RANGE_FILE
    header = read_header(path, KIND)
    try:
        m = dict(header.section("model"))
        cfg_keys = {f for f in RangeConfig.__dataclass_fields__}
        cfg = dict(m.pop("config", {}))
        unknown = sorted(set(cfg) - cfg_keys)
        if unknown:
            raise ConfigError(f"unknown range configuration key(s): {', '.join(unknown)}")
        return RangeModel(
            k={str(c): float(v) for c, v in dict(m["k"]).items()},
            k_default=float(m["k_default"]),
            focal_px=float(m["focal_px"]),
            camera_focal_px=(
                None if m.get("camera_focal_px") is None else float(m["camera_focal_px"])
            ),
            spread={str(c): float(v) for c, v in dict(m.get("spread", {})).items()},
            spread_default=float(m.get("spread_default", 0.0)),
            counts={str(c): int(v) for c, v in dict(m.get("counts", {})).items()},
            config=RangeConfig(**cfg).validate(),
        )
    except (KeyError, TypeError, ValueError, ConfigError) as err:
        raise ModelError(f"malformed range model ({err})", path) from None


def resolve_source(source: str, model: RangeModel | None) -> str:
    """The offset source ``detect`` uses: ``auto`` is ``fused`` with a range model and
    ``network`` without; ``size`` and ``fused`` need one."""
    if source not in OFFSET_SOURCES:
        from signhunter.errors import unknown_name

        raise unknown_name("offset source", source, OFFSET_SOURCES)
    if source == "auto":
        return "fused" if model is not None else "network"
    if source in ("size", "fused") and model is None:
        raise ConfigError(
            f"offsets {source!r} need the model folder's {RANGE_FILE} "
            "(fit one with `signhunter train range DATA --out MODEL_DIR`)"
        )
    return source


def apply_offsets(
    source: str, model: RangeModel | None, boxes, labels, width, height, forward_m, left_m
) -> tuple[np.ndarray, np.ndarray]:
    """The offsets of one resolved ``source`` (see :func:`resolve_source`)."""
    if source == "network":
        return np.asarray(forward_m, np.float64), np.asarray(left_m, np.float64)
    if source == "size":
        return model.size_offsets(boxes, labels, width)
    return fuse_offsets(model, boxes, labels, width, height, forward_m)
