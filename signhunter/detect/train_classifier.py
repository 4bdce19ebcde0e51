"""Training the crop classifier on the annotated boxes of the training segments.

Input contract: ``frames`` / ``annotations`` are FRAMES / ANNOTATIONS tables (ARTS v2 or
synthetic segments, box-only sets), ``roots`` maps each segment to its folder.

* **The detector's split.** :func:`signhunter.detect.split.split_sources` with the detector's
  ``test_fraction``, ``split_radius_m``, ``block_frames`` and ``seed``: the same segments are
  held out, so neither model has seen a sign of the test segments.
* **The crops** (:mod:`.classifier_crops`): real annotation crops as canvases, faces and
  look-alikes drawn by the :class:`~.classifier_crops.CropRenderers` handed in, random
  background patches, a detector's mined false positives; **augmented** by
  :mod:`.classifier_augment` (the detector's box noise, blur, JPEG, noise; class-balanced).
* AdamW, one warm-up epoch then cosine; cross-entropy with label smoothing, plus the box
  head's smooth L1 on sign crops. Deterministic given the seed (numpy Generator of
  ``(seed, epoch)`` for every draw, ``torch.manual_seed`` for the initial weights).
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

from signhunter.detect.classifier_augment import (
    augment,
    balanced_weights,
    box_targets,
)
from signhunter.detect.classifier_crops import (
    CropRenderers,
    CropSet,
    collect_crops,
    join_crops,
    negative_boxes,
    render_canvases,
    render_negatives,
)
from signhunter.detect.classifier_scores import score_classifier
from signhunter.detect.config import ClassifierConfig, ClassifierTrainConfig
from signhunter.errors import InputError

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
class _TrainingData:
    """Everything :func:`train_classifier` trains and scores on, cut once."""

    classes: tuple[str, ...]
    cfg: ClassifierConfig
    train_set: CropSet  # real crops first (``n_real``), then drawn and mined ones
    test_set: CropSet | None  # exact crops of the held-out annotations
    test_negatives: CropSet | None  # exact crops of the held-out mined false positives
    n_real: int
    n_rendered: int
    n_negatives: dict
    train_segments: list[str]
    test_segments: list[str]
    skipped: list[tuple[str, str]]
    dropped: int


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
    renderers: CropRenderers | None = None,
) -> ClassifierTrainResult:
    """Train on the training segments' annotation crops, score top-1 on the held-out segments'
    and write ``classifier.safetensors`` + ``classifier.json`` into ``out_dir``.

    ``cfg.classes`` empty: the training annotations' sorted labels (with ``renderers`` and
    ``train_cfg.renders_per_class``, every class they draw too; with ``train_cfg.background``,
    :data:`~signhunter.detect.classifier.BACKGROUND` last). ``negatives``: a detections table of
    (some of) these segments by the detector this classifier serves; its false positives
    (:func:`~.classifier_crops.negative_boxes`) are background crops, those of the held-out
    segments score the background's rejection rate. ``sources``: each data source's name,
    segments and mixing weight (as the detector's, :func:`.split.split_sources`: box-only sets
    are split in blocks, each source on its own); a source's crops are drawn in proportion to
    its weight. Box-only sets' boxes train the classes they are labelled with. ``renderers``:
    faces and look-alikes to draw (None: real crops and background patches only).
    """
    from signhunter.detect.classifier import save_classifier

    tc = train_cfg.validate()
    t0 = time.perf_counter()
    data = _prepare(frames, annotations, roots, cfg, tc, on_step, negatives, sources, renderers)
    model, ema = _fit(data, tc, on_step)
    metrics = score_classifier(model, data)
    seconds = time.perf_counter() - t0
    metrics |= {
        "n_train_crops": data.n_real,
        "n_rendered_crops": data.n_rendered,
        "final_loss": ema,
        "n_test_negatives": 0 if data.test_negatives is None else len(data.test_negatives.labels),
        "n_train_negatives": data.n_negatives,
    }
    provenance = {
        "command": command,
        "train_config": dataclasses.asdict(tc),
        "train_segments": data.train_segments,
        "test_segments": data.test_segments,
        "metrics": metrics,
        "skipped_frames": [list(s) for s in data.skipped],
        "dropped_annotations": data.dropped,
        "seconds": seconds,
    }
    out = save_classifier(model, out_dir, provenance)
    return ClassifierTrainResult(
        out,
        data.classes,
        data.train_segments,
        data.test_segments,
        data.n_real,
        metrics["n_test_crops"],
        metrics["n_test_unseen_class"],
        metrics["test_accuracy"],
        metrics["test_accuracy_known_classes"],
        metrics["per_class"],
        metrics["train_accuracy"],
        tc.epochs,
        float(ema),
        data.skipped,
        data.dropped,
        seconds,
        data.n_rendered,
        metrics["sign_retention"],
        metrics["background_rejection"],
        data.n_negatives,
    )


def _prepare(frames, annotations, roots, cfg, tc, on_step, negatives, sources, renderers):
    """Split as the detector does, fix the class list, cut every crop: a :class:`_TrainingData`."""
    from signhunter.detect.classifier import BACKGROUND
    from signhunter.detect.split import box_only_segments, split_training
    from signhunter.io.boxsets import ignored

    if len(frames) == 0:
        raise InputError("no frames to train on")
    if negatives is not None:  # a box-only set's "false positives" may be signs it never boxed
        negatives = negatives[~negatives["segment"].isin(box_only_segments(frames))]
    split = split_training(frames, annotations, roots, sources, tc)
    frames, roots = split.frames, split.roots
    ann = split.annotations.reset_index(drop=True)
    ann = ann[~ignored(ann)]  # ignore boxes are neither a class nor background
    ok = ((ann["x2"] > ann["x1"]) & (ann["y2"] > ann["y1"])).to_numpy()
    dropped = int((~ok).sum())
    ann = ann[ok]
    train_segs, test_segs = split.train_segments, split.test_segments
    train_ann = ann[ann["segment"].isin(train_segs)]
    test_ann = ann[ann["segment"].isin(test_segs)]
    drawing = renderers if (renderers is not None and tc.renders_per_class) else None
    classes = tuple(cfg.classes)
    if not classes:
        labels = set(train_ann["label"])
        if drawing is not None:  # rendered faces: every class they draw can be learned
            labels |= set(drawing.classes)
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

    patches = (
        np.random.default_rng((tc.seed, 1_000_003))
        if tc.renders_per_class or tc.background
        else None
    )
    train_set, skipped = collect_crops(frames, train_ann, roots, cfg, True, frame_done, patches)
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
    if drawing is not None and backgrounds is not None:
        rng = np.random.default_rng((tc.seed, 1_000_004))
        r = render_canvases(drawing, classes, backgrounds, tc.renders_per_class, cfg, rng)
        n_rendered = len(r.labels)
        train_set = join_crops(train_set, r)
    n_negatives = {"patches": 0, "look-alikes": 0, "mined": 0}
    test_neg = None
    if tc.background:
        bg = classes.index(BACKGROUND)
        if backgrounds is not None:
            rng = np.random.default_rng((tc.seed, 1_000_005))
            r = render_negatives(renderers, backgrounds, tc.distractors_per_kind, bg, cfg, rng)
            n_negatives["patches"] = len(backgrounds)
            n_negatives["look-alikes"] = len(r.labels) - len(backgrounds)
            train_set = join_crops(train_set, r)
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
                train_set = join_crops(train_set, r)
            if len(m_test):
                test_neg, skipped_n = collect_crops(frames, m_test, roots, cfg, False)
                skipped += skipped_n
    test_set = None
    if len(test_ann):
        test_set, skipped_t = collect_crops(frames, test_ann, roots, cfg, False, frame_done)
        skipped += skipped_t
    cfg = dataclasses.replace(cfg, box_head=tc.refine_boxes).validate()
    return _TrainingData(
        classes=classes,
        cfg=cfg,
        train_set=train_set,
        test_set=test_set,
        test_negatives=test_neg,
        n_real=n_real,
        n_rendered=n_rendered,
        n_negatives=n_negatives,
        train_segments=train_segs,
        test_segments=test_segs,
        skipped=skipped,
        dropped=dropped,
    )


def _fit(data: _TrainingData, tc, on_step):
    """The training loop: ``(model in eval mode, final loss EMA)``."""
    import torch

    from signhunter.detect.classifier import BACKGROUND, CropClassifier

    classes, cfg, train_set = data.classes, data.cfg, data.train_set
    torch.manual_seed(tc.seed)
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
    return model.eval(), ema
