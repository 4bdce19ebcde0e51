"""The crop classifier's training crops: cut from annotated frames, drawn by renderers, mined.

* **Crops precomputed once.** Each frame holding an annotation is decoded once. A training
  annotation is kept as a *canvas*: the square of ``CANVAS`` times the crop side around the
  box centre, at ``CANVAS`` x ``crop_px`` (uint8, 3 x 80 x 80 = 19 kB for the default 40 px);
  an epoch cuts its jittered crops from the canvases in memory (:mod:`.classifier_augment`),
  so no frame is decoded again. A test annotation is kept as its exact crop
  (:func:`~signhunter.detect.classifier.crops_from_image`, the function ``detect`` uses).
* **Drawn crops** come from a :class:`CropRenderers` handed in (the synthetic catalogue's
  faces and look-alikes, :func:`signhunter.synth.renderers.catalogue_renderers`): this module
  draws nothing itself and knows no catalogue.
* **Mined negatives**: a detector's false positives (:func:`negative_boxes`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.detect.config import ClassifierConfig
from signhunter.errors import InputError

CANVAS = 2.0  # a training canvas covers CANVAS x the crop square, at CANVAS x crop_px

# an RGBA (h, w, 4) uint8 drawing ``height_px`` tall, drawn with the generator
Face = Callable[[str, int, np.random.Generator], np.ndarray]
LookAlike = Callable[[int, np.random.Generator], np.ndarray]


@dataclass(frozen=True)
class CropRenderers:
    """What the classifier may train on besides real crops: ``face(code, height_px, rng)``
    draws a sign of one of ``classes``; ``look_alikes[kind](height_px, rng)`` draws a thing
    that is not a sign (a billboard, a licence plate, ...), a background example."""

    classes: tuple[str, ...]
    face: Face
    look_alikes: dict[str, LookAlike] = field(default_factory=dict)


@dataclass
class CropSet:
    """Crops of annotations in memory: ``pixels`` (N, 3, P, P) uint8 and class indices."""

    pixels: np.ndarray
    labels: np.ndarray  # int64, -1 = a class the classifier does not have
    names: list[str]  # label strings
    box_wh: np.ndarray  # (N, 2) box width and height, in canvas pixels (canvases only)
    backgrounds: np.ndarray | None = None  # (F, 3, P, P) uint8 random patches, one a frame


def _canvas_windows(boxes: np.ndarray, cfg: ClassifierConfig) -> np.ndarray:
    from signhunter.detect.classifier import crop_squares

    sq = crop_squares(boxes, cfg.context)
    c = (sq[:, :2] + sq[:, 2:]) / 2
    half = (sq[:, 2:] - sq[:, :2]) * CANVAS / 2
    return np.concatenate([c - half, c + half], axis=1)


def collect_crops(
    frames: pd.DataFrame,
    annotations: pd.DataFrame,
    roots: dict[str, Path],
    cfg: ClassifierConfig,
    canvas: bool,
    on_frame: Callable[[int, int], None] | None = None,
    background_rng: np.random.Generator | None = None,
) -> tuple[CropSet, list[tuple[str, str]]]:
    """Decode each frame of ``annotations`` once and cut its boxes: exact crops (``canvas``
    False) or training canvases. Also the unreadable frames (path, reason), skipped.
    ``background_rng``: also cut one random square patch a frame (side 16-240 px) as a
    canvas, the backgrounds of rendered faces."""
    import torch

    from signhunter.detect.classifier import _as_chw_float, crops_from_image, resample
    from signhunter.detect.data import read_rgb

    index = {c: i for i, c in enumerate(cfg.classes)}
    size = round(cfg.crop_px * CANVAS) if canvas else cfg.crop_px
    sizes = {
        (s, im): (int(w), int(h))
        for s, im, w, h in frames[["segment", "image", "width", "height"]].itertuples(index=False)
    }
    pixels, labels, names, whs, skipped, backs = [], [], [], [], [], []
    groups = annotations.groupby(["segment", "image"], sort=True)
    total = len(groups)
    for n, ((seg, image), ann) in enumerate(groups):
        path = Path(roots[seg]) / image
        try:
            img = read_rgb(path)
        except InputError as err:
            skipped.append((str(path), err.message))
            continue
        h, w = img.shape[:2]
        if (seg, image) in sizes and sizes[(seg, image)] != (w, h):
            skipped.append((str(path), f"image is {w}x{h}, the frames table says otherwise"))
            continue
        boxes = ann[["x1", "y1", "x2", "y2"]].to_numpy(np.float64)
        if canvas:
            win = _canvas_windows(boxes, cfg)
            t = _as_chw_float(img)[None]
            rois = torch.cat([torch.zeros(len(win), 1), torch.from_numpy(win).float()], 1)
            crops = resample(t, rois, size)
            if background_rng is not None:
                side = background_rng.uniform(16, 240)
                x0 = background_rng.uniform(0, max(1.0, w - side))
                y0 = background_rng.uniform(0, max(1.0, h - side))
                bg = resample(t, [[0, x0, y0, x0 + side, y0 + side]], size)
                backs.append((bg.clamp(0, 1) * 255).round().to(torch.uint8).numpy())
            scale = size / (win[:, 2] - win[:, 0])
            whs.append((boxes[:, 2:] - boxes[:, :2]) * scale[:, None])
        else:
            crops = crops_from_image(img, boxes, cfg)
        pixels.append((crops.clamp(0, 1) * 255).round().to(torch.uint8).numpy())
        labels += [index.get(lab, -1) for lab in ann["label"]]
        names += list(ann["label"])
        if on_frame is not None:
            on_frame(n + 1, total)
    if pixels:
        px = np.concatenate(pixels)
    else:
        px = np.zeros((0, 3, size, size), np.uint8)
    wh = np.concatenate(whs) if whs else np.zeros((0, 2))
    bgs = np.concatenate(backs) if backs else None
    return CropSet(px, np.asarray(labels, np.int64), names, wh, bgs), skipped


def paste_centred(face, backgrounds, box_px, squeeze, size, rng):
    """``(canvas (3, P, P) uint8, (w, h))``: an RGBA ``face`` squeezed horizontally by a
    factor drawn from ``squeeze`` (None: not at all), scaled so its longer side is ``box_px``
    times a factor from ``size``, dimmed or lit (x 0.6-1.1) and pasted by its alpha at the
    centre of a random one of ``backgrounds`` (F, 3, P, P)."""
    import cv2

    p = backgrounds.shape[-1]
    fh, fw = face.shape[:2]
    fw_seen = fw * rng.uniform(*squeeze) if squeeze is not None else fw
    scale = box_px * rng.uniform(*size) / max(fh, fw_seen)
    tw, th = max(1, round(fw_seen * scale)), max(1, round(fh * scale))
    small = cv2.resize(face, (tw, th), interpolation=cv2.INTER_AREA)
    canvas = backgrounds[int(rng.integers(len(backgrounds)))].transpose(1, 2, 0).copy()
    x0, y0 = (p - tw) // 2, (p - th) // 2
    xs, ys = slice(max(0, x0), min(p, x0 + tw)), slice(max(0, y0), min(p, y0 + th))
    part = small[ys.start - y0 : ys.stop - y0, xs.start - x0 : xs.stop - x0]
    a = part[..., 3:].astype(np.float32) / 255.0
    rgb = part[..., :3].astype(np.float32) * rng.uniform(0.6, 1.1)
    region = canvas[ys, xs].astype(np.float32)
    canvas[ys, xs] = np.clip(a * rgb + (1 - a) * region, 0, 255).astype(np.uint8)
    return canvas.transpose(2, 0, 1), (tw, th)


def render_canvases(
    renderers: CropRenderers,
    classes: tuple[str, ...],
    backgrounds: np.ndarray,
    per_class: int,
    cfg: ClassifierConfig,
    rng: np.random.Generator,
) -> CropSet:
    """``per_class`` training canvases of every class of ``classes`` that ``renderers`` can
    draw: the face drawn 10-64 px tall (so small ones are coarse), squeezed horizontally to
    70-100 % (seen at an angle), dimmed or lit (x 0.6-1.1), scaled so that it fills the canvas
    as an annotated box does, and pasted by its alpha on a random background patch. Gives the
    classes no training segment holds (and the thin tail) examples; the usual augmentation
    follows."""
    p = backgrounds.shape[-1]
    box_px = p / CANVAS / (1 + 2 * cfg.context)  # a box's longer side in a canvas
    drawable = set(renderers.classes)
    pixels, labels, names, whs = [], [], [], []
    for k, code in enumerate(classes):
        if code not in drawable:
            continue  # real crops only
        for _ in range(per_class):
            face = renderers.face(code, int(rng.integers(10, 65)), rng)
            canvas, wh = paste_centred(face, backgrounds, box_px, (0.7, 1.0), (0.9, 1.1), rng)
            pixels.append(canvas)
            labels.append(k)
            names.append(code)
            whs.append(wh)
    if not pixels:
        return CropSet(
            np.zeros((0, 3, p, p), np.uint8), np.zeros(0, np.int64), [], np.zeros((0, 2))
        )
    return CropSet(np.stack(pixels), np.asarray(labels, np.int64), names, np.asarray(whs, float))


def render_negatives(
    renderers: CropRenderers | None,
    backgrounds: np.ndarray,
    per_kind: int,
    label: int,
    cfg: ClassifierConfig,
    rng: np.random.Generator,
) -> CropSet:
    """Training canvases of class ``label`` (the background): every random background patch
    as it is, and ``per_kind`` look-alikes of each kind of ``renderers`` drawn 10-64 px tall
    and pasted like the faces of :func:`render_canvases` -- the things a sign detector is
    fooled by."""
    from signhunter.detect.classifier import BACKGROUND

    p = backgrounds.shape[-1]
    box_px = p / CANVAS / (1 + 2 * cfg.context)
    pixels = [b for b in backgrounds]
    whs = [(box_px, box_px)] * len(backgrounds)
    for draw in renderers.look_alikes.values() if renderers else ():
        for _ in range(per_kind):
            face = draw(int(rng.integers(10, 65)), rng)
            canvas, wh = paste_centred(face, backgrounds, box_px, None, (0.8, 1.1), rng)
            pixels.append(canvas)
            whs.append(wh)
    n = len(pixels)
    return CropSet(
        np.stack(pixels) if n else np.zeros((0, 3, p, p), np.uint8),
        np.full(n, label, np.int64),
        [BACKGROUND] * n,
        np.asarray(whs, float).reshape(-1, 2),
    )


def negative_boxes(
    detections: pd.DataFrame,
    annotations: pd.DataFrame,
    iou_max: float,
    limit: int,
    min_score: float = 0.0,
) -> pd.DataFrame:
    """The detector's false positives as pseudo-annotations of class ``BACKGROUND``: the
    detections (of annotated frames) scoring at least ``min_score`` (the detector's own score,
    ``det_score`` of a two-stage table) that overlap no annotation of their frame by more than
    ``iou_max``, the ``limit`` highest-scoring. Columns ``segment, image, x1, y1, x2, y2,
    label, score``."""
    from signhunter.boxes import box_iou
    from signhunter.detect.classifier import BACKGROUND

    cols = ["segment", "image", "x1", "y1", "x2", "y2"]
    own = "det_score" if "det_score" in detections.columns else "score"
    detections = detections[detections[own] >= min_score].assign(score=detections[own])
    annotated = annotations.groupby(["segment", "image"], sort=False)
    groups = {k: g[cols[2:]].to_numpy(np.float64) for k, g in annotated}
    keep = []
    for key, dg in detections.groupby(["segment", "image"], sort=False):
        truth = groups.get(key)
        if truth is None:
            continue  # an unannotated frame: nothing says its detections are wrong
        box = dg[cols[2:]].to_numpy(np.float64)
        ok = (box[:, 2] > box[:, 0]) & (box[:, 3] > box[:, 1])
        worst = box_iou(box, truth).max(axis=1) if len(truth) else np.zeros(len(dg))
        keep.append(dg[ok & (worst <= iou_max)])
    if not keep:
        return pd.DataFrame(columns=[*cols, "label", "score"])
    neg = pd.concat(keep, ignore_index=True)
    neg = neg.sort_values("score", ascending=False, kind="stable").head(limit)
    return neg[cols + ["score"]].assign(label=BACKGROUND).reset_index(drop=True)


def join_crops(a: CropSet, b: CropSet) -> CropSet:
    return CropSet(
        np.concatenate([a.pixels, b.pixels]),
        np.concatenate([a.labels, b.labels]),
        a.names + b.names,
        np.concatenate([a.box_wh, b.box_wh]),
    )
