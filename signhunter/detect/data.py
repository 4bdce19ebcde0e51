"""Training samples for GPS-RetinaNet from a survey's frames and annotations.

Input contract: ``frames`` is a FRAMES table, ``annotations`` an ANNOTATIONS table (the readers'
output, :func:`signhunter.io.segments.read_survey`), ``roots`` maps a segment name to its folder;
an image file is ``roots[segment] / image``.

Targets: boxes in pixels and labels (index in the class list) as in the annotation; the offset
target is the annotated sign position turned into the camera frame of *that* frame's recorded pose
by the inverse transform (``geo.position_to_offset``; ``forward_m`` along the heading, ``left_m``
to the left), in metres.

Views. Training sees crops cut at native scale (far signs are a few pixels; a downscaled frame
would erase them) plus the crop's place in the full frame as two coordinate channels
(``model.coordinate_channels``), because a crop alone cannot know its bearing. Which augmentation
keeps the offset targets true:

* crops: yes (the coordinate channels say where the crop was);
* horizontal flip: only with ``left_m`` negated and the coordinate channels taken from the
  mirrored frame (x -> W - x): a mirrored image is what a mirrored world would look like from the
  same camera, where every sign is as far ahead and as far to the *other* side;
* brightness/contrast: yes;
* rescaling: no. It changes a sign's apparent size at the same distance (a different focal
  length), which is exactly the cue the GPS subnet learns distance from.

Every view is drawn from a numpy Generator seeded by ``(seed, step, k)``, so a run and its
resumed continuation see the same views.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.errors import InputError

MIN_VISIBLE = 0.5  # share of a box's area that must lie inside a crop for it to stay a target
MIN_SIDE_PX = 2.0


@dataclass(frozen=True)
class FrameSample:
    """One frame and its targets (boxes in original pixels, offsets in metres)."""

    segment: str
    image: str
    path: str
    width: int
    height: int
    boxes: np.ndarray  # (n, 4) float32
    labels: np.ndarray  # (n,) int64
    offsets: np.ndarray  # (n, 2) float32: forward_m, left_m; NaN where no position (box-only)
    # (m, 4) boxes that are neither a sign to learn nor background (see io.boxsets)
    ignore: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.float32))

    @property
    def box_only(self) -> bool:
        """No annotated position: views may be rescaled (there are no metres to keep true)."""
        return not np.isfinite(self.offsets).any()


@dataclass(frozen=True)
class View:
    """A crop (``x0, y0, w, h`` in frame pixels) of sample ``index``, optionally mirrored."""

    index: int
    x0: int
    y0: int
    w: int
    h: int
    flip: bool
    seed: int
    scale: float = 1.0  # output pixels per frame pixel (box-only frames only)


def read_rgb(path: str | Path) -> np.ndarray:
    """(H, W, 3) uint8 RGB; InputError naming the file when it cannot be decoded."""
    from signhunter.io.images import read_image

    return read_image(path)


def target_offsets(annotations: pd.DataFrame, transform: str = "spherical") -> np.ndarray:
    """(n, 2) float32 ``forward_m, left_m`` of each annotated sign from its frame's camera pose."""
    from signhunter.geo import CAMERA_POSE, float_columns, position_to_offset

    if len(annotations) == 0:
        return np.zeros((0, 2), np.float32)
    fwd, left = position_to_offset(
        *float_columns(annotations, *CAMERA_POSE, "lat", "lon"), method=transform
    )
    return np.stack([fwd, left], axis=1).astype(np.float32)


def build_samples(
    frames: pd.DataFrame,
    annotations: pd.DataFrame,
    roots: dict[str, Path],
    classes: tuple[str, ...],
    transform: str = "spherical",
) -> tuple[list[FrameSample], int]:
    """One :class:`FrameSample` per frame (frames without signs included); also the number of
    annotations dropped because their label is not in ``classes`` or their box is degenerate."""
    index = {c: i for i, c in enumerate(classes)}
    ann = annotations.reset_index(drop=True)
    from signhunter.io.boxsets import ignored

    skip = ignored(ann)
    ign_groups = {k: g for k, g in ann[skip].groupby(["segment", "image"], sort=False)}
    ann = ann[~skip].reset_index(drop=True)
    ok = (
        ann["label"].map(index).notna().to_numpy()
        & ((ann["x2"] > ann["x1"]) & (ann["y2"] > ann["y1"])).to_numpy()
    )
    dropped = int((~ok).sum())
    ann = ann[ok].reset_index(drop=True)
    offsets = target_offsets(ann, transform)
    groups = {
        key: idx for key, idx in ann.groupby(["segment", "image"], sort=False).indices.items()
    }
    samples = []
    for row in frames.itertuples(index=False):
        idx = groups.get((row.segment, row.image), np.zeros(0, np.int64))
        sub = ann.iloc[idx]
        ig = ign_groups.get((row.segment, row.image))
        samples.append(
            FrameSample(
                segment=str(row.segment),
                image=str(row.image),
                path=str(Path(roots[row.segment]) / row.image),
                width=int(row.width),
                height=int(row.height),
                boxes=sub[["x1", "y1", "x2", "y2"]].to_numpy(np.float32).reshape(-1, 4),
                labels=sub["label"].map(index).to_numpy(np.int64),
                offsets=offsets[idx].reshape(-1, 2),
                ignore=np.zeros((0, 4), np.float32)
                if ig is None
                else ig[["x1", "y1", "x2", "y2"]].to_numpy(np.float32).reshape(-1, 4),
            )
        )
    return samples, dropped


def plan_view(
    samples: list[FrameSample],
    rng: np.random.Generator,
    crop: tuple[int, int] | None,
    positive_fraction: float,
    flip: bool,
    weights: tuple[np.ndarray, np.ndarray] | None = None,
    members: np.ndarray | None = None,
    scale_range: tuple[float, float] = (1.0, 1.0),
) -> View:
    """Draw one training view. Positive views are centred near an annotated sign, chosen with
    probability ``weights`` (rarer classes more often); the others anywhere in any frame of
    ``members`` (default: every sample). A box-only frame's view is rescaled by a factor drawn
    log-uniformly from ``scale_range`` (a frame with positions never is: see the module)."""
    do_flip = bool(flip and rng.random() < 0.5)
    seed = int(rng.integers(2**31))
    if weights is not None and len(weights[0]) and rng.random() < positive_fraction:
        owners, p = weights
        pick = int(rng.choice(len(owners), p=p))
        i, j = owners[pick]
        s = samples[i]
        cx = (s.boxes[j, 0] + s.boxes[j, 2]) / 2
        cy = (s.boxes[j, 1] + s.boxes[j, 3]) / 2
    else:
        i = (
            int(rng.integers(len(samples)))
            if members is None
            else int(members[rng.integers(len(members))])
        )
        s = samples[i]
        cx, cy = rng.random() * s.width, rng.random() * s.height
    scale = 1.0
    if s.box_only and scale_range != (1.0, 1.0):
        lo, hi = np.log(scale_range[0]), np.log(scale_range[1])
        scale = float(np.exp(lo + (hi - lo) * rng.random()))
    if crop is None:
        return View(i, 0, 0, s.width, s.height, do_flip, seed, scale)
    w = min(int(round(crop[0] / scale)), s.width)
    h = min(int(round(crop[1] / scale)), s.height)
    # the sign lands anywhere in the middle 80% of the crop
    x0 = cx - w * (0.1 + 0.8 * rng.random())
    y0 = cy - h * (0.1 + 0.8 * rng.random())
    x0 = int(np.clip(round(x0), 0, s.width - w))
    y0 = int(np.clip(round(y0), 0, s.height - h))
    return View(i, x0, y0, w, h, do_flip, seed, scale)


def positive_weights(samples: list[FrameSample], power: float = 0.5, members=None):
    """``(owners, p)``: every annotation (sample, box index) of ``members`` (default: every
    sample) and its draw probability, proportional to count(class) ** -power (heavy-tailed
    classes get seen)."""
    owners, labels = [], []
    for i in range(len(samples)) if members is None else members:
        s = samples[int(i)]
        for j, lab in enumerate(s.labels):
            owners.append((int(i), j))
            labels.append(int(lab))
    if not owners:
        return np.zeros((0, 2), np.int64), np.zeros(0)
    labels = np.asarray(labels)
    counts = np.bincount(labels)
    w = counts[labels].astype(np.float64) ** -power
    return np.asarray(owners, np.int64), w / w.sum()


def _crop_boxes(
    boxes: np.ndarray, x0: int, y0: int, w: int, h: int
) -> tuple[np.ndarray, np.ndarray]:
    """Boxes moved into a crop and clipped to it; also which are still targets (see MIN_*)."""
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    boxes = boxes.copy()
    boxes[:, [0, 2]] = np.clip(boxes[:, [0, 2]] - x0, 0, w)
    boxes[:, [1, 3]] = np.clip(boxes[:, [1, 3]] - y0, 0, h)
    bw, bh = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    return boxes, (bw >= MIN_SIDE_PX) & (bh >= MIN_SIDE_PX) & (bw * bh >= MIN_VISIBLE * area)


def view_tensors(sample: FrameSample, view: View, image: np.ndarray, colour_jitter: float = 0.0):
    """``(image (5, h, w) float32, target)`` for one view of a decoded frame.

    The target has ``boxes`` (crop pixels), ``labels``, ``offsets`` (metres; ``left_m``
    negated when mirrored; NaN where the annotation has no position) and ``ignore`` (boxes
    whose anchors are neither positives nor negatives). The coordinate channels hold the
    crop's place in the (mirrored) full frame. A view with ``scale != 1`` is resized by it.
    """
    import torch
    import torch.nn.functional as F

    from signhunter.detect.model import coordinate_channels

    H, W = image.shape[:2]
    if (W, H) != (sample.width, sample.height):
        raise InputError(
            f"image is {W}x{H} but the table says {sample.width}x{sample.height}", sample.path
        )
    x0, y0, w, h = view.x0, view.y0, view.w, view.h
    pixels = image[y0 : y0 + h, x0 : x0 + w]
    boxes, keep = _crop_boxes(sample.boxes, x0, y0, w, h)
    boxes, labels, offsets = boxes[keep], sample.labels[keep], sample.offsets[keep].copy()
    ignore, seen = _crop_boxes(sample.ignore, x0, y0, w, h)
    ignore = ignore[seen]
    cx0 = x0
    if view.flip:
        pixels = pixels[:, ::-1]
        boxes = np.stack([w - boxes[:, 2], boxes[:, 1], w - boxes[:, 0], boxes[:, 3]], axis=1)
        ignore = np.stack([w - ignore[:, 2], ignore[:, 1], w - ignore[:, 0], ignore[:, 3]], 1)
        offsets[:, 1] = -offsets[:, 1]  # mirrored world: the sign is on the other side
        cx0 = W - (x0 + w)  # where the crop sits in the mirrored frame
    img = torch.from_numpy(np.ascontiguousarray(pixels)).permute(2, 0, 1).float() / 255.0
    if colour_jitter > 0:
        rng = np.random.default_rng(view.seed)
        gain = 1 + colour_jitter * (2 * rng.random() - 1)
        bias = colour_jitter * 0.5 * (2 * rng.random() - 1)
        img = (img * gain + bias).clamp(0, 1)
    img = torch.cat([img, coordinate_channels(h, w, cx0, y0, W, H)], dim=0)
    if view.scale != 1.0:
        out = (max(1, int(round(h * view.scale))), max(1, int(round(w * view.scale))))
        sy, sx = out[0] / h, out[1] / w
        img = F.interpolate(
            img[None], size=out, mode="bilinear", antialias=True, align_corners=False
        )[0]
        boxes = boxes * np.array([sx, sy, sx, sy], np.float32)
        ignore = ignore * np.array([sx, sy, sx, sy], np.float32)
    target = {
        "boxes": torch.from_numpy(boxes.astype(np.float32)).reshape(-1, 4),
        "labels": torch.from_numpy(labels.astype(np.int64)),
        "offsets": torch.from_numpy(offsets.astype(np.float32)).reshape(-1, 2),
        "ignore": torch.from_numpy(ignore.astype(np.float32)).reshape(-1, 4),
    }
    return img, target


class TrainViews:
    """A map-style dataset of every view of a run: item ``step * batch + k`` is view k of step
    ``step``, drawn from ``default_rng((seed, step, k))``. Unreadable frames give ``None``
    (counted by the loop) instead of stopping the run.

    ``sources``: the sample indices of each training source and its mixing weight; a view first
    draws its source in proportion to the weights, then a view of that source (default: one
    source of every sample).
    """

    def __init__(
        self,
        samples,
        steps,
        batch_size,
        crop,
        positive_fraction,
        flip,
        colour_jitter,
        seed,
        sources: list[tuple[np.ndarray, float]] | None = None,
        scale_range: tuple[float, float] = (1.0, 1.0),
    ):
        self.samples = samples
        self.steps, self.batch_size = steps, batch_size
        self.crop, self.positive_fraction, self.flip = crop, positive_fraction, flip
        self.colour_jitter, self.seed = colour_jitter, seed
        self.scale_range = scale_range
        if sources is None:
            sources = [(np.arange(len(samples)), 1.0)]
        sources = [(np.asarray(m, np.int64), float(w)) for m, w in sources if len(m) and w > 0]
        self.members = [m for m, _ in sources]
        mix = np.array([w for _, w in sources], np.float64)
        self.mix = mix / mix.sum()
        self.weights = [positive_weights(samples, members=m) for m in self.members]

    def __len__(self) -> int:
        return self.steps * self.batch_size

    def view(self, i: int) -> View:
        step, k = divmod(i, self.batch_size)
        rng = np.random.default_rng((self.seed, step, k))
        src = 0 if len(self.mix) == 1 else int(rng.choice(len(self.mix), p=self.mix))
        return plan_view(
            self.samples,
            rng,
            self.crop,
            self.positive_fraction,
            self.flip,
            self.weights[src],
            self.members[src] if len(self.mix) > 1 else None,
            self.scale_range,
        )

    def __getitem__(self, i: int):
        v = self.view(i)
        s = self.samples[v.index]
        try:
            return view_tensors(s, v, read_rgb(s.path), self.colour_jitter)
        except InputError as err:
            return ("skip", str(err))


def collate(items):
    """Batches stay lists (images of different sizes); skipped items come back as messages."""
    good = [it for it in items if not (isinstance(it, tuple) and it and it[0] == "skip")]
    skipped = [it[1] for it in items if isinstance(it, tuple) and it and it[0] == "skip"]
    return [g[0] for g in good], [g[1] for g in good], skipped
