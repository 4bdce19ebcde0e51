"""Training the crop classifier on the annotated boxes of the training segments.

Input contract: ``frames`` / ``annotations`` are FRAMES / ANNOTATIONS tables (ARTS v2 or
synthetic segments), ``roots`` maps each segment to its folder.

* **The detector's split.** :func:`signhunter.detect.train.split_segments` with the detector's
  ``test_fraction``, ``split_radius_m`` and ``seed``: the same segments are held out, so neither
  model has seen a sign of the test segments.
* **Crops precomputed once.** Each frame holding an annotation is decoded once. A training
  annotation is kept as a *canvas*: the square of twice the crop side around the box centre, at
  twice ``crop_px`` (uint8, 3 x 80 x 80 = 19 kB for the default 40 px); an epoch cuts its jittered
  crops from the canvases in memory (``roi_align``), so no frame is decoded again. A test
  annotation is kept as its exact crop (:func:`~signhunter.detect.classifier.crops_from_image`,
  the function ``detect`` uses).
* **Augmentation mimics the detector's box noise:** the crop's centre moves by up to
  ``centre_jitter`` (10 %) of the box's width / height and its side is scaled by
  1 +- ``size_jitter`` (15 %); then brightness / contrast, Gaussian blur (far signs), JPEG
  re-encoding at quality 20-80 and pixel noise. No mirroring: it turns a left-turn sign into
  a right-turn one.
* **Class balance:** each epoch draws as many crops as there are training annotations, with
  replacement, with probability ~ count(class) ** -0.5 (the heavy tail gets seen; as the
  detector's positive views).
* AdamW, one warm-up epoch then cosine; cross-entropy with label smoothing. Deterministic given
  the seed (numpy Generator of ``(seed, epoch)`` for every draw, ``torch.manual_seed`` for the
  initial weights and dropout).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.detect.config import ClassifierConfig, ClassifierTrainConfig
from signhunter.errors import InputError

CANVAS = 2.0  # a training canvas covers CANVAS x the crop square, at CANVAS x crop_px

# on_step(phase, done, total, info): phase "crops" (frames decoded) or "train" (steps)
OnStep = Callable[[str, int, int, dict], None]


@dataclass
class ClassifierTrainResult:
    out_dir: Path
    classes: tuple[str, ...]
    train_segments: list[str]
    test_segments: list[str]
    n_train: int  # real annotation crops
    n_test: int
    n_test_unseen: int  # test crops whose class no training crop has (always counted wrong)
    accuracy: float | None  # top-1 on the held-out segments' annotation crops
    known_accuracy: float | None  # the same over the test crops of classes it was trained on
    per_class: dict  # label -> {"n", "correct", "accuracy"}
    train_accuracy: float  # top-1 on the (unjittered) training crops
    epochs: int
    final_loss: float
    skipped_frames: list[tuple[str, str]]
    dropped_annotations: int
    seconds: float
    n_rendered: int = 0  # rendered catalogue faces trained on besides
    sign_retention: float | None = None  # held-out sign crops still called a sign
    background_rejection: float | None = None  # held-out mined false positives called background
    n_negatives: dict = dataclasses.field(default_factory=dict)  # background crops by source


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


def _paste_centred(face, backgrounds, box_px, squeeze, size, rng):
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
    classes: tuple[str, ...],
    backgrounds: np.ndarray,
    per_class: int,
    cfg: ClassifierConfig,
    rng: np.random.Generator,
) -> CropSet:
    """``per_class`` training canvases of every class of ``classes`` that the synthetic sign
    catalogue can draw (``synth.faces.render_face``, with its legend variants and wear): the face
    drawn 10-64 px tall (so small ones are coarse), squeezed horizontally to 70-100 % (seen at an
    angle), dimmed or lit (x 0.6-1.1), scaled so that it fills the canvas as an annotated box
    does, and pasted by its alpha on a random background patch. Gives the classes no training
    segment holds (and the thin tail) examples; the usual augmentation follows."""

    from signhunter.errors import SignhunterError
    from signhunter.synth.catalogue import get_class
    from signhunter.synth.faces import render_face

    p = backgrounds.shape[-1]
    box_px = p / CANVAS / (1 + 2 * cfg.context)  # a box's longer side in a canvas
    pixels, labels, names, whs = [], [], [], []
    for k, code in enumerate(classes):
        try:
            sign = get_class(code)
        except SignhunterError:
            continue  # not a catalogue class: real crops only
        for _ in range(per_class):
            face = render_face(sign, int(rng.integers(10, 65)), rng)
            canvas, wh = _paste_centred(face, backgrounds, box_px, (0.7, 1.0), (0.9, 1.1), rng)
            pixels.append(canvas)
            labels.append(k)
            names.append(code)
            whs.append(wh)
    if not pixels:
        return CropSet(
            np.zeros((0, 3, p, p), np.uint8), np.zeros(0, np.int64), [], np.zeros((0, 2))
        )
    return CropSet(np.stack(pixels), np.asarray(labels, np.int64), names, np.asarray(whs, float))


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
    from signhunter.detect.classifier import BACKGROUND
    from signhunter.detect.evaluation import _iou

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
        worst = _iou(box, truth).max(axis=1) if len(truth) else np.zeros(len(dg))
        keep.append(dg[ok & (worst <= iou_max)])
    if not keep:
        return pd.DataFrame(columns=[*cols, "label", "score"])
    neg = pd.concat(keep, ignore_index=True)
    neg = neg.sort_values("score", ascending=False, kind="stable").head(limit)
    return neg[cols + ["score"]].assign(label=BACKGROUND).reset_index(drop=True)


def render_negatives(
    backgrounds: np.ndarray,
    per_kind: int,
    label: int,
    cfg: ClassifierConfig,
    rng: np.random.Generator,
) -> CropSet:
    """Training canvases of class ``label`` (the background): every random background patch
    as it is, and ``per_kind`` look-alikes of each ``synth.distractors`` kind (billboards,
    licence plates, business signs, ...) drawn 10-64 px tall and pasted like the rendered faces
    of :func:`render_canvases` -- the things a sign detector is fooled by."""

    from signhunter.detect.classifier import BACKGROUND
    from signhunter.synth.distractors import DISTRACTORS, render_distractor

    p = backgrounds.shape[-1]
    box_px = p / CANVAS / (1 + 2 * cfg.context)
    pixels = [b for b in backgrounds]
    whs = [(box_px, box_px)] * len(backgrounds)
    for kind in DISTRACTORS:
        for _ in range(per_kind):
            face, _, _ = render_distractor(kind, int(rng.integers(10, 65)), rng)
            canvas, wh = _paste_centred(face, backgrounds, box_px, None, (0.8, 1.1), rng)
            pixels.append(canvas)
            whs.append(wh)
    n = len(pixels)
    return CropSet(
        np.stack(pixels) if n else np.zeros((0, 3, p, p), np.uint8),
        np.full(n, label, np.int64),
        [BACKGROUND] * n,
        np.asarray(whs, float).reshape(-1, 2),
    )


def _join(a: CropSet, b: CropSet) -> CropSet:
    return CropSet(
        np.concatenate([a.pixels, b.pixels]),
        np.concatenate([a.labels, b.labels]),
        a.names + b.names,
        np.concatenate([a.box_wh, b.box_wh]),
    )


def box_targets(windows: np.ndarray, box_wh: np.ndarray, p: int) -> np.ndarray:
    """The box head's targets: each canvas's box (centred in its P x P canvas, ``box_wh``) as
    ``x1, y1, x2, y2`` shares of its crop window (``windows`` (B, 4) in canvas pixels)."""
    side = (windows[:, 2] - windows[:, 0])[:, None]
    half = np.asarray(box_wh, np.float64) / 2
    box = np.concatenate([p / 2 - half, p / 2 + half], axis=1)
    return (box - np.concatenate([windows[:, :2], windows[:, :2]], axis=1)) / side


def augment(canvases, box_wh, rng: np.random.Generator, cfg: ClassifierConfig, tc):
    """``(crops, windows)``: (B, 3, S, S) float training crops from canvases (B, 3, P, P)
    uint8 -- jittered crop square (the detector's box noise), then brightness / contrast, blur,
    JPEG and noise -- and each crop's window (B, 4) in canvas pixels (:func:`box_targets`)."""
    import cv2
    import torch

    from signhunter.detect.classifier import resample

    b, _, p, _ = canvases.shape
    s = cfg.crop_px
    side = p / CANVAS  # the unjittered crop square, in canvas pixels
    scale = 1 + tc.size_jitter * (2 * rng.random(b) - 1)
    shift = tc.centre_jitter * (2 * rng.random((b, 2)) - 1) * box_wh
    c = p / 2 + shift
    half = (side * scale / 2)[:, None]
    win = np.concatenate([np.arange(b)[:, None], c - half, c + half], axis=1)
    imgs = torch.from_numpy(canvases).float().div_(255.0)
    x = resample(imgs, win, s)
    gain = 1 + tc.colour_jitter * (2 * rng.random(b) - 1)
    bias = 0.4 * tc.colour_jitter * (2 * rng.random(b) - 1)
    x = (x - 0.5) * torch.from_numpy(gain).float()[:, None, None, None] + 0.5
    x = (x + torch.from_numpy(bias).float()[:, None, None, None]).clamp_(0, 1)
    out = (x * 255).round().to(torch.uint8).permute(0, 2, 3, 1).numpy().copy()
    blur = rng.random(b) < tc.blur_prob
    sigma = rng.uniform(0.4, 1.4, b)
    jpeg = rng.random(b) < tc.jpeg_prob
    quality = rng.integers(20, 81, b)
    for i in range(b):
        if blur[i]:
            out[i] = cv2.GaussianBlur(out[i], (0, 0), float(sigma[i]))
        if jpeg[i]:
            ok, enc = cv2.imencode(".jpg", out[i], [cv2.IMWRITE_JPEG_QUALITY, int(quality[i])])
            if ok:
                out[i] = cv2.imdecode(enc, cv2.IMREAD_UNCHANGED).reshape(out[i].shape)
    x = torch.from_numpy(out).permute(0, 3, 1, 2).float().div_(255.0)
    noise = torch.from_numpy(rng.normal(0, 1, x.shape).astype(np.float32))
    x = x + noise * torch.from_numpy(rng.uniform(0, 0.03, b)).float()[:, None, None, None]
    return x.clamp_(0, 1), win[:, 1:]


def centre_crops(canvases: np.ndarray, cfg: ClassifierConfig):
    """The unjittered crops of canvases (what the exact crop of the box would be)."""
    import torch

    from signhunter.detect.classifier import resample

    b, _, p, _ = canvases.shape
    half = p / CANVAS / 2
    lo, hi = np.full(b, p / 2 - half), np.full(b, p / 2 + half)
    win = np.stack([np.arange(b), lo, lo, hi, hi], axis=1)
    return resample(torch.from_numpy(canvases).float().div_(255.0), win, cfg.crop_px)


def balanced_weights(labels: np.ndarray, power: float) -> np.ndarray:
    """Draw probability of each crop, ~ count(its class) ** -power, summing to one."""
    counts = np.bincount(labels)
    w = counts[labels].astype(np.float64) ** -power
    return w / w.sum()


def _predict(model, crops, batch: int = 512, sign: bool = False):
    """Predicted class indices (never the background) of ``crops``; ``sign``: also each
    crop's probability of being a sign."""
    from signhunter.detect.classifier import classify

    out = [classify(model, crops[i : i + batch]) for i in range(0, len(crops), batch)]
    idx = np.concatenate([o[0] for o in out]) if out else np.zeros(0, np.int64)
    if not sign:
        return idx
    return idx, (np.concatenate([o[2] for o in out]) if out else np.zeros(0, np.float32))


def per_class_accuracy(names: list[str], truth: np.ndarray, pred: np.ndarray) -> dict:
    """label -> {"n", "correct", "accuracy", "known"}; ``known`` False: a class the classifier
    does not have (never trained on), which it can never get right."""
    result: dict = {}
    for name, t, p in zip(names, truth, pred, strict=True):
        r = result.setdefault(name, {"n": 0, "correct": 0, "known": bool(t >= 0)})
        r["n"] += 1
        r["correct"] += int(t >= 0 and t == p)
    for r in result.values():
        r["accuracy"] = r["correct"] / r["n"]
    return dict(sorted(result.items()))


def train_classifier(
    frames: pd.DataFrame,
    annotations: pd.DataFrame,
    roots: dict[str, Path],
    out_dir: str | Path,
    cfg: ClassifierConfig = ClassifierConfig(),
    train_cfg: ClassifierTrainConfig = ClassifierTrainConfig(),
    on_step: OnStep | None = None,
    command: str = "",
    negatives: pd.DataFrame | None = None,
    sources: list[tuple[str, list[str], float]] | None = None,
) -> ClassifierTrainResult:
    """Train on the training segments' annotation crops, score top-1 on the held-out segments'
    and write ``classifier.safetensors`` + ``classifier.json`` into ``out_dir``.

    ``cfg.classes`` empty: the training annotations' sorted labels (and, with
    ``train_cfg.background``, :data:`~signhunter.detect.classifier.BACKGROUND` last).
    ``negatives``: a detections table of (some of) these segments by the detector this
    classifier serves; its false positives (:func:`negative_boxes`) are background crops, those
    of the held-out segments score the background's rejection rate. ``sources``: each data
    source's name, segments and mixing weight (as the detector's, :func:`.train.split_sources`:
    box-only sets are split in blocks, each source on its own); a source's crops are drawn in
    proportion to its weight. Box-only sets' boxes train the classes they are labelled with.
    """
    import torch

    from signhunter.detect.classifier import BACKGROUND, CropClassifier, save_classifier
    from signhunter.detect.train import box_only_segments, split_sources
    from signhunter.io.boxsets import ignored

    tc = train_cfg.validate()
    t0 = time.perf_counter()
    if len(frames) == 0:
        raise InputError("no frames to train on")
    if negatives is not None:  # a box-only set's "false positives" may be signs it never boxed
        negatives = negatives[~negatives["segment"].isin(box_only_segments(frames))]
    split = split_sources(
        frames,
        annotations,
        roots,
        sources,
        tc.test_fraction,
        tc.split_radius_m,
        tc.seed,
        tc.block_frames,
    )
    frames, roots = split.frames, split.roots
    ann = split.annotations.reset_index(drop=True)
    ann = ann[~ignored(ann)]  # ignore boxes are neither a class nor background
    ok = ((ann["x2"] > ann["x1"]) & (ann["y2"] > ann["y1"])).to_numpy()
    dropped = int((~ok).sum())
    ann = ann[ok]
    train_segs, test_segs = split.train_segments, split.test_segments
    train_ann = ann[ann["segment"].isin(train_segs)]
    test_ann = ann[ann["segment"].isin(test_segs)]
    classes = tuple(cfg.classes)
    if not classes:
        labels = set(train_ann["label"])
        if tc.renders_per_class:  # rendered faces: every catalogue class can be learned
            from signhunter.synth.catalogue import class_codes

            labels |= set(class_codes())
        classes = tuple(sorted(labels - {BACKGROUND}))
    if not classes or len(train_ann) == 0:
        raise InputError("the training segments hold no annotated sign")
    if tc.background and BACKGROUND not in classes:
        classes = (*classes, BACKGROUND)
    cfg = dataclasses.replace(cfg, classes=classes).validate()
    n_frames = train_ann.groupby(["segment", "image"]).ngroups
    n_frames += test_ann.groupby(["segment", "image"]).ngroups if len(test_ann) else 0

    done = [0]

    def frame_done(_i, _n):
        done[0] += 1
        if on_step is not None:
            on_step("crops", done[0], n_frames, {})

    train_set, skipped = collect_crops(
        frames,
        train_ann,
        roots,
        cfg,
        True,
        frame_done,
        np.random.default_rng((tc.seed, 1_000_003))
        if tc.renders_per_class or tc.background
        else None,
    )
    known = train_set.labels >= 0
    if not known.all():  # only with an explicit class list: labels outside it are dropped
        dropped += int((~known).sum())
        train_set = CropSet(
            train_set.pixels[known],
            train_set.labels[known],
            [n for n, k in zip(train_set.names, known, strict=True) if k],
            train_set.box_wh[known],
        )
    if len(train_set.labels) == 0:
        raise InputError("no training crop could be read (every annotated frame unreadable)")
    n_real, n_rendered = len(train_set.labels), 0
    backgrounds = train_set.backgrounds
    if tc.renders_per_class and backgrounds is not None:
        rng = np.random.default_rng((tc.seed, 1_000_004))
        r = render_canvases(classes, backgrounds, tc.renders_per_class, cfg, rng)
        n_rendered = len(r.labels)
        train_set = _join(train_set, r)
    n_negatives = {"patches": 0, "look-alikes": 0, "mined": 0}
    test_neg = None
    if tc.background:
        bg = classes.index(BACKGROUND)
        if backgrounds is not None:
            rng = np.random.default_rng((tc.seed, 1_000_005))
            r = render_negatives(backgrounds, tc.distractors_per_kind, bg, cfg, rng)
            n_negatives["patches"] = len(backgrounds)
            n_negatives["look-alikes"] = len(r.labels) - len(backgrounds)
            train_set = _join(train_set, r)
        if negatives is not None and len(negatives):
            mined = negative_boxes(
                negatives, ann, tc.negative_iou, len(negatives), tc.negative_min_score
            )
            # the cap is on the training crops (memory); the held-out ones all score
            m_train = mined[mined["segment"].isin(train_segs)].head(tc.max_negatives)
            m_test = mined[mined["segment"].isin(test_segs)]
            if len(m_train):
                r, skipped_n = collect_crops(frames, m_train, roots, cfg, True)
                skipped += skipped_n
                n_negatives["mined"] = len(r.labels)
                train_set = _join(train_set, r)
            if len(m_test):
                test_neg, skipped_n = collect_crops(frames, m_test, roots, cfg, False)
                skipped += skipped_n
    test_set, skipped_t = (
        collect_crops(frames, test_ann, roots, cfg, False, frame_done)
        if len(test_ann)
        else (None, [])
    )
    skipped += skipped_t

    torch.manual_seed(tc.seed)
    cfg = dataclasses.replace(cfg, box_head=tc.refine_boxes).validate()
    has_box = train_set.labels != (classes.index(BACKGROUND) if BACKGROUND in classes else -2)
    model = CropClassifier(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    loss_fn = torch.nn.CrossEntropyLoss(label_smoothing=tc.label_smoothing)
    n = len(train_set.labels)
    per_epoch = max(1, math.ceil(n / tc.batch_size))
    total = per_epoch * tc.epochs
    p = balanced_weights(train_set.labels, tc.balance_power)
    if tc.background:  # the background, however many crops it has, is this share of a batch
        is_bg = train_set.labels == classes.index(BACKGROUND)
        if is_bg.any() and (~is_bg).any():
            p = np.where(
                is_bg,
                p * tc.background_share / p[is_bg].sum(),
                p * (1 - tc.background_share) / p[~is_bg].sum(),
            )
    step, ema = 0, None
    model.train()
    for epoch in range(tc.epochs):
        rng = np.random.default_rng((tc.seed, epoch))
        order = rng.choice(n, size=n, replace=True, p=p)
        for b in range(per_epoch):
            idx = order[b * tc.batch_size : (b + 1) * tc.batch_size]
            x, win = augment(train_set.pixels[idx], train_set.box_wh[idx], rng, cfg, tc)
            y = torch.from_numpy(train_set.labels[idx])
            # linear warm-up over the first epoch, then cosine to 5 %
            t = step / max(1, total - per_epoch)
            lr = tc.lr * (
                (step + 1) / per_epoch
                if step < per_epoch
                else 0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(1.0, t)))
            )
            for g in opt.param_groups:
                g["lr"] = lr
            logits, rel = model.forward_all(x)
            loss = loss_fn(logits, y)
            if rel is not None and has_box[idx].any():  # no box to refine in a background crop
                target = box_targets(win, train_set.box_wh[idx], train_set.pixels.shape[-1])
                m = torch.from_numpy(has_box[idx])
                t = torch.from_numpy(target.astype(np.float32))[m]
                loss = loss + tc.box_weight * torch.nn.functional.smooth_l1_loss(
                    rel[m], t, beta=0.02
                )
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            step += 1
            v = float(loss.detach())
            ema = v if ema is None else 0.95 * ema + 0.05 * v
            if on_step is not None:
                on_step("train", step, total, {"loss": ema, "epoch": epoch + 1})
    model.eval()
    # train accuracy on the real crops (the rendered ones follow them in the set)
    train_pred = np.concatenate(
        [
            _predict(model, centre_crops(train_set.pixels[i : min(i + 512, n_real)], cfg))
            for i in range(0, n_real, 512)
        ]
    )
    train_acc = float(np.mean(train_pred == train_set.labels[:n_real]))
    accuracy, known_acc, per_class, n_test, unseen = None, None, {}, 0, 0
    retention, rejection = None, None
    if test_neg is not None and len(test_neg.labels):
        _, sign_p = _predict(
            model, torch.from_numpy(test_neg.pixels).float().div_(255.0), sign=True
        )
        rejection = float(np.mean(sign_p < 0.5))
    if test_set is not None and len(test_set.labels):
        crops = torch.from_numpy(test_set.pixels).float().div_(255.0)
        pred, sign_p = _predict(model, crops, sign=True)
        retention = float(np.mean(sign_p >= 0.5))
        truth = test_set.labels
        n_test, unseen = len(truth), int((truth < 0).sum())
        accuracy = float(np.mean((truth >= 0) & (pred == truth)))
        if (truth >= 0).any():
            known_acc = float(np.mean(pred[truth >= 0] == truth[truth >= 0]))
        per_class = per_class_accuracy(test_set.names, truth, pred)
    seconds = time.perf_counter() - t0
    metrics = {
        "test_accuracy": accuracy,
        "test_accuracy_known_classes": known_acc,
        "train_accuracy": train_acc,
        "n_train_crops": n_real,
        "n_rendered_crops": n_rendered,
        "n_test_crops": n_test,
        "n_test_unseen_class": unseen,
        "per_class": per_class,
        "final_loss": ema,
        # background class: share of held-out sign crops still called a sign, and of held-out
        # mined false positives called background (both at p(sign) 0.5)
        "sign_retention": retention,
        "background_rejection": rejection,
        "n_test_negatives": 0 if test_neg is None else int(len(test_neg.labels)),
        "n_train_negatives": n_negatives,
    }
    provenance = {
        "command": command,
        "train_config": dataclasses.asdict(tc),
        "train_segments": train_segs,
        "test_segments": test_segs,
        "metrics": metrics,
        "skipped_frames": [list(s) for s in skipped],
        "dropped_annotations": dropped,
        "seconds": seconds,
    }
    out = save_classifier(model, out_dir, provenance)
    return ClassifierTrainResult(
        out,
        classes,
        train_segs,
        test_segs,
        n_real,
        n_test,
        unseen,
        accuracy,
        known_acc,
        per_class,
        train_acc,
        tc.epochs,
        float(ema),
        skipped,
        dropped,
        seconds,
        n_rendered,
        retention,
        rejection,
        n_negatives,
    )
