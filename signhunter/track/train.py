"""Training the similarity network (paper, Methods, Similarity Network; Results, Table
"similarity_heuristic").

``train_similarity(annotations, load_image, noise, config)``:

1. ``config.copies`` corrupted copies of the annotations (:func:`noise.apply_noise`), each
   with fresh detector noise; 32x32 crops of each noisy box (images are read once per frame)
   and one grid snapshot per frame and copy;
2. pairs (:mod:`signhunter.track.pairs`), split 80/10/10 by segment (when there are fewer than
   three segments, by blocks of ``BLOCK_FRAMES`` frames instead, so that a tiny data set still
   has a test split);
3. binary cross-entropy on the logit (label 1 = different signs), Adam at ``lr`` (0.01),
   ``epochs`` (20) passes in shuffled batches; the weights of the epoch with the lowest
   validation loss are kept (the paper does not say which epoch it ships);
4. the error percentiles of the paper's table on the test split: ``|output - label|`` at
   50, 75, 90, 95, 97, 98, 99 %.

``load_image(segment, image) -> array`` is the only I/O and is passed in; an image it cannot
read (InputError) is a counted skip whose detections get zero crops.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from signhunter.errors import InputError
from signhunter.track.config import SimilarityConfig, SimilarityTrainConfig
from signhunter.track.features import crops as make_crops
from signhunter.track.features import det_arrays, pair_features, snapshot
from signhunter.track.noise import NoiseModel, apply_noise
from signhunter.track.pairs import PairIndex, build_pairs, split_groups

PERCENTILES = (50, 75, 90, 95, 97, 98, 99)
BLOCK_FRAMES = 10


@dataclass
class PairData:
    """Everything the network needs for a pair set, as arrays."""

    pair: np.ndarray  # (P, 21) float32
    cls_a: np.ndarray
    cls_b: np.ndarray
    crop_a: np.ndarray  # (P,) rows into crops
    crop_b: np.ndarray
    snap_a: np.ndarray  # (P,) rows into snapshots
    snap_b: np.ndarray
    crops: np.ndarray  # (N, S, S, 3) uint8
    snapshots: np.ndarray  # (F, C, G, G) float16
    y: np.ndarray
    index: PairIndex


@dataclass
class TrainResult:
    net: object
    history: list = field(default_factory=list)
    percentiles: dict = field(default_factory=dict)
    test_metrics: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    skipped_images: list = field(default_factory=list)


def corrupted_copies(
    annotations: pd.DataFrame,
    noise: NoiseModel,
    copies: int,
    rng: np.random.Generator,
    classes,
    persistent: float = 0.0,
) -> pd.DataFrame:
    """``copies`` corrupted copies of the annotations, stacked, with truth columns kept."""
    parts = []
    for c in range(copies):
        d = apply_noise(annotations, noise, rng, classes, persistent)
        d["true_label"] = annotations["label"].astype(str).to_numpy(object)
        d["true_lat"] = annotations["lat"].to_numpy(np.float64)
        d["true_lon"] = annotations["lon"].to_numpy(np.float64)
        d["copy"] = c
        parts.append(d)
    out = pd.concat(parts, ignore_index=True)
    return out


def build_pair_data(
    dets: pd.DataFrame,
    load_image: Callable[[str, str], np.ndarray] | None,
    model: SimilarityConfig,
    train: SimilarityTrainConfig,
    rng: np.random.Generator,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[PairData, list]:
    """Crops, snapshots, pair features and labels of a corrupted-annotations table."""
    dets = dets.reset_index(drop=True)
    if "copy" not in dets:
        dets["copy"] = 0
    n_seg = dets["segment"].nunique()
    if n_seg >= 3:
        dets["split_unit"] = dets["segment"].astype(str)
    else:
        dets["split_unit"] = (
            dets["segment"].astype(str) + "#" + (dets["frame"] // BLOCK_FRAMES).astype(str)
        )
    # one snapshot per (copy, segment, frame)
    frame_id = dets.groupby(["copy", "segment", "frame"], sort=True).ngroup().to_numpy()
    arr = det_arrays(dets, model.classes, frame_key=frame_id)
    n_frames = int(frame_id.max()) + 1 if len(dets) else 0
    snaps = np.zeros((n_frames, model.snapshot_channels, model.grid, model.grid), np.float16)
    if n_frames:
        order = np.argsort(frame_id, kind="stable")
        bounds = np.flatnonzero(np.diff(frame_id[order])) + 1
        for rows in np.split(order, bounds):
            snaps[frame_id[rows[0]]] = snapshot(
                arr.take(rows), model.vocabulary, model.grid, model.position_scale_m
            )
    # crops: each image read once for all copies
    crops = np.zeros((len(dets), model.crop_size, model.crop_size, 3), np.uint8)
    skipped: list = []
    groups = list(dets.groupby(["segment", "image"], sort=True).indices.items())
    for done, ((segment, image), rows) in enumerate(groups):
        img = None
        if load_image is not None:
            try:
                img = load_image(str(segment), str(image))
            except InputError as err:
                skipped.append(str(err))
        if img is not None:
            crops[rows] = make_crops(img, arr.box[rows], model.crop_size)
        if progress is not None:
            progress(done + 1, len(groups))
    if train.crop_dropout > 0 and len(crops):
        crops[rng.random(len(crops)) < train.crop_dropout] = 0
    index = build_pairs(
        dets, train.max_gap, train.hard_radius_m, train.hard_negative_weight, split_key="split_unit"
    )
    pair = pair_features(arr.take(index.a), arr.take(index.b), model.position_scale_m)
    data = PairData(
        pair=pair,
        cls_a=arr.cls[index.a],
        cls_b=arr.cls[index.b],
        crop_a=index.a,
        crop_b=index.b,
        snap_a=frame_id[index.a],
        snap_b=frame_id[index.b],
        crops=crops,
        snapshots=snaps,
        y=index.y,
        index=index,
    )
    return data, skipped


def _batch_tensors(data: PairData, rows: np.ndarray):
    import torch

    return (
        torch.from_numpy(data.pair[rows]),
        torch.from_numpy(data.cls_a[rows]),
        torch.from_numpy(data.cls_b[rows]),
        torch.from_numpy(data.crops[data.crop_a[rows]]),
        torch.from_numpy(data.crops[data.crop_b[rows]]),
        torch.from_numpy(data.snapshots[data.snap_a[rows]].astype(np.float32)),
        torch.from_numpy(data.snapshots[data.snap_b[rows]].astype(np.float32)),
    )


def predict(net, data: PairData, rows: np.ndarray, batch: int = 4096) -> np.ndarray:
    """Network outputs (distances in [0, 1]) of the pairs ``rows``."""
    import torch

    out = []
    net.eval()
    with torch.no_grad():
        for s in range(0, len(rows), batch):
            out.append(net(*_batch_tensors(data, rows[s : s + batch])).numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def error_percentiles(pred: np.ndarray, y: np.ndarray) -> dict:
    """The paper's table: percentile -> error |pred - y| not exceeded by that share of pairs."""
    if len(pred) == 0:
        return {}
    err = np.abs(pred.astype(np.float64) - y.astype(np.float64))
    return {int(p): float(np.percentile(err, p)) for p in PERCENTILES}


def pair_metrics(pred: np.ndarray, y: np.ndarray, cutoff: float = 0.7) -> dict:
    if len(pred) == 0:
        return {}
    same = y == 0
    return {
        "pairs": int(len(y)),
        "accuracy_at_0.5": float(np.mean((pred > 0.5) == (y == 1))),
        "positives_under_cutoff": float(np.mean(pred[same] <= cutoff)) if same.any() else None,
        "negatives_over_cutoff": float(np.mean(pred[~same] > cutoff)) if (~same).any() else None,
        "bce": float(_bce(pred, y)),
    }


def _bce(pred, y):
    p = np.clip(pred.astype(np.float64), 1e-7, 1 - 1e-7)
    return -np.mean(y * np.log(p) + (1 - y) * np.log(1 - p))


def train_similarity(
    annotations: pd.DataFrame,
    load_image: Callable[[str, str], np.ndarray] | None,
    noise: NoiseModel,
    config: SimilarityTrainConfig,
    progress: Callable[[str, int, int, str], None] | None = None,
) -> TrainResult:
    """Train a similarity network on ``annotations`` (ANNOTATIONS DataFrame, several segments).

    ``progress(stage, done, total, info)`` is called for the crops and after every epoch.
    The model's class list is ``config.model.classes`` or, when empty, the sorted labels.
    """
    import torch

    from signhunter.track.similarity import SimilarityNet

    if len(annotations) == 0:
        raise InputError("no annotations to train the similarity network on")
    if config.num_threads:
        torch.set_num_threads(config.num_threads)
    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)
    model_cfg = config.model
    if not model_cfg.classes:
        from dataclasses import replace

        model_cfg = replace(model_cfg, classes=tuple(sorted(set(map(str, annotations["label"])))))
    dets = corrupted_copies(
        annotations, noise, config.copies, rng, model_cfg.classes, config.persistent_noise
    )

    def crop_progress(done, total):
        if progress:
            progress("crops", done, total, "")

    data, skipped = build_pair_data(dets, load_image, model_cfg, config, rng, crop_progress)
    if len(data.y) == 0:
        raise InputError("no training pairs: the annotations have no consecutive frames with signs")
    split = split_groups(len(data.index.groups), config.split, rng)[data.index.group]
    rows = {name: np.flatnonzero(split == k) for k, name in enumerate(("train", "val", "test"))}
    if len(rows["train"]) == 0:
        raise InputError("the training split is empty: give more segments")
    net = SimilarityNet(model_cfg)
    opt = torch.optim.Adam(net.parameters(), lr=config.lr)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    gen = torch.Generator().manual_seed(config.seed)
    history = []
    best = (np.inf, None)
    for epoch in range(config.epochs):
        net.train()
        perm = rows["train"][torch.randperm(len(rows["train"]), generator=gen).numpy()]
        total, n = 0.0, 0
        for s in range(0, len(perm), config.batch_size):
            batch = perm[s : s + config.batch_size]
            logits = net.logits(*_batch_tensors(data, batch))
            loss = loss_fn(logits, torch.from_numpy(data.y[batch]))
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(batch)
            n += len(batch)
        entry = {"epoch": epoch + 1, "train_bce": total / max(n, 1)}
        if len(rows["val"]):
            entry["val_bce"] = float(_bce(predict(net, data, rows["val"]), data.y[rows["val"]]))
        history.append(entry)
        score = entry.get("val_bce", entry["train_bce"])
        if score < best[0]:
            best = (score, {k: v.detach().clone() for k, v in net.state_dict().items()})
        if progress:
            info = f"train {entry['train_bce']:.4f}" + (
                f" val {entry['val_bce']:.4f}" if "val_bce" in entry else ""
            )
            progress("epochs", epoch + 1, config.epochs, info)
    net.load_state_dict(best[1])
    net.eval()
    eval_rows = rows["test"] if len(rows["test"]) else rows["val"]
    pred = predict(net, data, eval_rows)
    counts = {name: int(len(r)) for name, r in rows.items()} | data.index.counts()
    counts["segments"] = int(annotations["segment"].nunique())
    counts["annotations"] = int(len(annotations))
    return TrainResult(
        net=net,
        history=history,
        percentiles=error_percentiles(pred, data.y[eval_rows]),
        test_metrics=pair_metrics(pred, data.y[eval_rows]),
        counts=counts,
        skipped_images=skipped,
    )
