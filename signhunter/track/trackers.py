"""The association costs the tracker can use, behind one small protocol and a name lookup.

A tracker turns two sets of detections of one segment (the last detection of each live track,
and the detections of the current frame) into an (n, m) cost matrix in [0, 1]; the stage then
pairs them with :func:`signhunter.assignment.assign` and the cutoff.

``learned``
    The similarity network (paper, Methods, Similarity Network): its output for every pair, all
    n x m pairs in one batched forward pass. Each detection's crop and each frame's snapshot is
    encoded once per segment and cached, so a detection that becomes a track's tail costs
    nothing more.
``geometric``
    No learning: ``d / scale`` (Haversine distance between the predicted positions, 25 m costs
    1) + 0.5 when the classes differ + 0.5 when the bearing is inconsistent (the sign changed
    sides of the camera, or its bearing from the heading shrank although the car approached:
    a sign passed by a forward-moving camera only ever drifts outwards), clipped to [0, 1].
``iou``
    ``1 - IoU`` of the boxes: what video trackers assume (a box moves little between frames).
    At one frame per second and 8 m spacing it mostly does not hold: the baseline shows that.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from signhunter.boxes import box_iou
from signhunter.errors import unknown_name
from signhunter.geo import haversine_m
from signhunter.track.config import TrackConfig
from signhunter.track.features import DetArrays, crops, own_offsets, pair_features, snapshot


@dataclass
class SegmentContext:
    """One segment's detections and what trackers cache about them.

    ``dets``: all detections of the segment (rows are the indices the stage passes);
    ``frame_rows``: frame key -> rows of that frame; ``load_frame_image(frame_key)`` returns
    the frame's image or None (a missing image is counted by the loader, not here).
    """

    dets: DetArrays
    frame_rows: dict
    load_frame_image: Callable[[int], np.ndarray | None] | None = None
    cache: dict = field(default_factory=dict)


class Tracker(Protocol):
    name: str
    needs_images: bool
    classes: tuple

    def cost(self, rows_a: np.ndarray, rows_b: np.ndarray, ctx: SegmentContext) -> np.ndarray:
        """(len(rows_a), len(rows_b)) costs in [0, 1] between detections of ``ctx.dets``."""
        ...


class IouTracker:
    name = "iou"
    needs_images = False
    classes: tuple = ()

    def __init__(self, config: TrackConfig):
        self.config = config

    def cost(self, rows_a, rows_b, ctx):
        return 1.0 - box_iou(ctx.dets.box[rows_a], ctx.dets.box[rows_b])


class GeometricTracker:
    name = "geometric"
    needs_images = False
    classes: tuple = ()
    CLASS_PENALTY = 0.5
    BEARING_PENALTY = 0.5
    SIDE_MARGIN_M = 1.0  # a sign within 1 m of the optical axis may flip sides by noise
    BEARING_TOLERANCE_DEG = 10.0

    def __init__(self, config: TrackConfig):
        self.config = config

    def cost(self, rows_a, rows_b, ctx):
        a, b = ctx.dets.take(rows_a), ctx.dets.take(rows_b)
        d = haversine_m(a.lat[:, None], a.lon[:, None], b.lat[None, :], b.lon[None, :])
        cost = d / self.config.geometric_scale_m
        cost = cost + self.CLASS_PENALTY * (a.label[:, None] != b.label[None, :])
        fa, la = own_offsets(a)
        fb, lb = own_offsets(b)
        flip = (la[:, None] * lb[None, :] < 0) & (
            np.minimum(np.abs(la)[:, None], np.abs(lb)[None, :]) > self.SIDE_MARGIN_M
        )
        ang_a = np.degrees(np.abs(np.arctan2(la, fa)))[:, None]
        ang_b = np.degrees(np.abs(np.arctan2(lb, fb)))[None, :]
        shrink = ang_b < ang_a - self.BEARING_TOLERANCE_DEG
        cost = cost + self.BEARING_PENALTY * (flip | shrink)
        return np.clip(cost, 0.0, 1.0)


class LearnedTracker:
    name = "learned"
    needs_images = True

    def __init__(self, config: TrackConfig, net=None):
        from signhunter.track.weights import load_similarity

        if net is None:
            net, _ = load_similarity(config.model_dir)
        self.net = net
        self.config = config
        self.classes = net.config.classes

    def _crop_codes(self, rows, ctx):
        import torch

        m = self.net.config
        codes = ctx.cache.setdefault("crop", {})
        missing = [int(r) for r in rows if int(r) not in codes]
        if missing:
            keys = ctx.dets.frame_key[missing]
            batch = []
            for k in np.unique(keys):
                frame_missing = [r for r, kk in zip(missing, keys, strict=True) if kk == k]
                img = ctx.load_frame_image(int(k)) if ctx.load_frame_image else None
                batch.append((frame_missing, crops(img, ctx.dets.box[frame_missing], m.crop_size)))
            all_rows = [r for rs, _ in batch for r in rs]
            with torch.no_grad():
                enc = self.net.encode_crops(torch.from_numpy(np.concatenate([c for _, c in batch])))
            for r, e in zip(all_rows, enc, strict=True):
                codes[r] = e
        return torch.stack([codes[int(r)] for r in rows])

    def _snapshot_codes(self, keys, ctx):
        import torch

        m = self.net.config
        codes = ctx.cache.setdefault("snap", {})
        for k in np.unique(keys):
            k = int(k)
            if k not in codes:
                snap = snapshot(
                    ctx.dets.take(ctx.frame_rows[k]), m.vocabulary, m.grid, m.position_scale_m
                )
                with torch.no_grad():
                    codes[k] = self.net.encode_snapshots(torch.from_numpy(snap[None]))[0]
        return torch.stack([codes[int(k)] for k in keys])

    def cost(self, rows_a, rows_b, ctx):
        import torch

        rows_a, rows_b = np.asarray(rows_a), np.asarray(rows_b)
        n, m = len(rows_a), len(rows_b)
        if n == 0 or m == 0:
            return np.zeros((n, m))
        crop_a, crop_b = self._crop_codes(rows_a, ctx), self._crop_codes(rows_b, ctx)
        snap_a = self._snapshot_codes(ctx.dets.frame_key[rows_a], ctx)
        snap_b = self._snapshot_codes(ctx.dets.frame_key[rows_b], ctx)
        ia = np.repeat(np.arange(n), m)
        ib = np.tile(np.arange(m), n)
        pair = pair_features(
            ctx.dets.take(rows_a[ia]), ctx.dets.take(rows_b[ib]), self.net.config.position_scale_m
        )
        cls = ctx.dets.cls
        out = np.empty(n * m, np.float32)
        step = self.config.batch_pairs
        with torch.no_grad():
            for s in range(0, n * m, step):
                sl = slice(s, s + step)
                ta, tb = torch.from_numpy(ia[sl]), torch.from_numpy(ib[sl])
                logits = self.net.head(
                    torch.from_numpy(pair[sl]),
                    torch.from_numpy(cls[rows_a[ia[sl]]]),
                    torch.from_numpy(cls[rows_b[ib[sl]]]),
                    crop_a[ta],
                    crop_b[tb],
                    snap_a[ta],
                    snap_b[tb],
                )
                out[sl] = torch.sigmoid(logits).numpy()
        return out.reshape(n, m).astype(np.float64)


TRACKERS: dict[str, type] = {
    "learned": LearnedTracker,
    "geometric": GeometricTracker,
    "iou": IouTracker,
}


def get_tracker(name: str, config: TrackConfig, **kwargs) -> Tracker:
    """The tracker called ``name`` (unknown: 'expected one of ...')."""
    try:
        cls = TRACKERS[name]
    except KeyError:
        raise unknown_name("tracking method", name, TRACKERS) from None
    return cls(config, **kwargs)
