"""The similarity network's inputs, computed with numpy from detection tables and images.

Three kinds of input (paper, Methods, Similarity Network):

* **pair features** (:func:`pair_features`): per pair of detections, the cameras' poses and the
  signs' predicted positions and boxes. Positions enter as metres in the frame of the first
  detection's camera (forward along its heading, left positive), never as degrees: float32 holds
  about 7 significant digits, so 44.16791 degrees is only resolved to ~1 m, and absolute
  coordinates would ask the network to learn the same rule at every place on Earth. The
  differences are taken in float64 (``geo.local_en``) and only then cast. Rotating into the
  camera frame also makes the inputs independent of the driving direction. Per pair (28 values,
  metres divided by ``position_scale_m``):

  ====  ==========================================================================
  0-1   camera B in camera A's frame (forward, left)
  2-3   sin, cos of heading B - heading A
  4-5   sign a in camera A's frame;  6-7 sign b in camera A's frame
  8-9   sign b in camera B's frame (its own offset: the bearing-consistency cue)
  10-12 sign b - sign a in camera A's frame (forward, left, length)
  13-16 box a (x1, y1, x2, y2) / image size;  17-20 box b
  21    1 when the predicted classes are equal (beyond the paper: with a heavy-tailed class
        list the embeddings alone cannot learn "same class" for classes seen a few times)
  22    change of the absolute bearing from the heading, (|bearing b| - |bearing a|) / 45 deg
        (beyond the paper: the bearing-consistency cue of the geometric baseline, made explicit)
  23-27 stack rank of a and b / 3, stack size of a and b / 3, 1 when the ranks are equal
        (beyond the paper: the signs of an assembly share class and position, and only their
        order on the post tells them apart; see :func:`stack_ranks`)
  ====  ==========================================================================

  The class enters separately, as an index into the model's vocabulary (last index = unknown),
  for the embedding of 50.

* **crops** (:func:`crop`): the box's pixels resized to 32x32x3 with bilinear interpolation
  (``cv2.INTER_LINEAR``), uint8 RGB.

* **snapshots** (:func:`snapshot`): a 10x10 grid over the image; each detection of the frame
  falls in the cell of its box centre. Depth (``SimilarityConfig.snapshot_channels``): channel 0
  the number of detections in the cell, then one channel per class of the vocabulary (+ unknown)
  counting them, then the mean forward and mean left offset (metres / ``position_scale_m``) of
  the cell's detections from their own camera: the class and GPS features the paper names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from signhunter.geo import local_en
from signhunter.track.assembly import in_column

N_PAIR_FEATURES = 28


@dataclass
class DetArrays:
    """Detections as arrays (float64 for positions), one row per detection.

    ``frame_key``: for each detection, the row of its frame's snapshot in whatever snapshot
    array goes with it (the caller's bookkeeping).
    """

    cam_lat: np.ndarray
    cam_lon: np.ndarray
    heading: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    box: np.ndarray  # (n, 4) float32 pixels
    width: np.ndarray
    height: np.ndarray
    cls: np.ndarray  # (n,) int64 vocabulary index
    label: np.ndarray  # (n,) object
    frame_key: np.ndarray
    stack_rank: np.ndarray | None = None  # filled by det_arrays (see stack_ranks)
    stack_size: np.ndarray | None = None

    def __post_init__(self):
        if self.stack_rank is None or self.stack_size is None:
            self.stack_rank, self.stack_size = stack_ranks(self.box, self.frame_key)

    def __len__(self) -> int:
        return len(self.lat)

    def take(self, idx) -> DetArrays:
        idx = np.asarray(idx, dtype=np.int64)
        return DetArrays(**{k: v[idx] for k, v in self.__dict__.items()})

    @staticmethod
    def concat(parts: list[DetArrays]) -> DetArrays:
        keys = DetArrays.__dataclass_fields__.keys()
        return DetArrays(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in keys})


def stack_ranks(box: np.ndarray, frame_key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each detection's place in its vertical stack of boxes, and the stack's size.

    Within one frame (same ``frame_key``), two boxes are in one stack when their x-ranges
    overlap by at least 30 % of the narrower and their centres are less than 2.5 times the
    taller height apart vertically (the signs of one post:
    :func:`signhunter.track.assembly.in_column`). The rank counts the stack members whose
    centre is higher in the image (0 = top). Boxes only: robust to the GPS noise that makes an
    assembly's members indistinguishable by position.
    """
    n = len(box)
    rank = np.zeros(n, np.float64)
    size = np.ones(n, np.float64)
    if n == 0:
        return rank, size
    b = box.astype(np.float64)
    order = np.argsort(frame_key, kind="stable")
    bounds = np.flatnonzero(np.diff(frame_key[order])) + 1
    for rows in np.split(order, bounds):
        if len(rows) < 2:
            continue
        cy = (b[rows, 1] + b[rows, 3]) / 2
        same = in_column(b[rows])
        rank[rows] = (same & (cy[None, :] < cy[:, None])).sum(axis=1)
        size[rows] = same.sum(axis=1)
    return rank, size


def class_index(labels, classes) -> np.ndarray:
    """Vocabulary index of each label; a label not in ``classes`` gets ``len(classes)``."""
    lookup = {c: i for i, c in enumerate(classes)}
    unknown = len(classes)
    return np.array([lookup.get(str(x), unknown) for x in labels], dtype=np.int64)


def det_arrays(
    df: pd.DataFrame, classes, image_width: int = 1920, image_height: int = 1080, frame_key=None
) -> DetArrays:
    """Arrays of a detections or annotations DataFrame (both have the columns used here).

    Image size comes from ``width``/``height`` columns when the table has them (annotations do,
    detections need not), else from the arguments.
    """
    n = len(df)
    w = df["width"].to_numpy(np.float64) if "width" in df else np.full(n, float(image_width))
    h = df["height"].to_numpy(np.float64) if "height" in df else np.full(n, float(image_height))
    return DetArrays(
        cam_lat=df["camera_lat"].to_numpy(np.float64),
        cam_lon=df["camera_lon"].to_numpy(np.float64),
        heading=df["camera_heading"].to_numpy(np.float64),
        lat=df["lat"].to_numpy(np.float64),
        lon=df["lon"].to_numpy(np.float64),
        box=df[["x1", "y1", "x2", "y2"]].to_numpy(np.float32),
        width=np.where(w > 0, w, image_width),
        height=np.where(h > 0, h, image_height),
        cls=class_index(df["label"], classes),
        label=df["label"].to_numpy(object),
        frame_key=np.zeros(n, np.int64) if frame_key is None else np.asarray(frame_key, np.int64),
    )


def to_camera_frame(cam_lat, cam_lon, heading_deg, lat, lon) -> tuple[np.ndarray, np.ndarray]:
    """Metres (forward, left) of ``(lat, lon)`` from a camera, flat-earth (float64).

    Forward unit vector in (east, north) is (sin h, cos h); left is (-cos h, sin h).
    """
    east, north = local_en(cam_lat, cam_lon, lat, lon)
    th = np.radians(np.asarray(heading_deg, dtype=np.float64))
    s, c = np.sin(th), np.cos(th)
    return east * s + north * c, -east * c + north * s


def own_offsets(d: DetArrays) -> tuple[np.ndarray, np.ndarray]:
    """Each detection's (forward, left) from its own camera."""
    return to_camera_frame(d.cam_lat, d.cam_lon, d.heading, d.lat, d.lon)


def pair_features(a: DetArrays, b: DetArrays, scale_m: float) -> np.ndarray:
    """(n, 28) float32 features of the pairs ``(a[i], b[i])`` (equal lengths), see module doc."""
    n = len(a)
    out = np.empty((n, N_PAIR_FEATURES), dtype=np.float64)
    ref = (a.cam_lat, a.cam_lon, a.heading)
    out[:, 0], out[:, 1] = to_camera_frame(*ref, b.cam_lat, b.cam_lon)
    dh = np.radians(b.heading - a.heading)
    out[:, 2], out[:, 3] = np.sin(dh), np.cos(dh)
    out[:, 4], out[:, 5] = to_camera_frame(*ref, a.lat, a.lon)
    out[:, 6], out[:, 7] = to_camera_frame(*ref, b.lat, b.lon)
    out[:, 8], out[:, 9] = own_offsets(b)
    out[:, 10] = out[:, 6] - out[:, 4]
    out[:, 11] = out[:, 7] - out[:, 5]
    out[:, 12] = np.hypot(out[:, 10], out[:, 11])
    for col in (0, 1, 4, 5, 6, 7, 8, 9, 10, 11, 12):
        out[:, col] /= scale_m
    out[:, 13:17] = _norm_box(a)
    out[:, 17:21] = _norm_box(b)
    out[:, 21] = a.label == b.label
    fa, la = own_offsets(a)
    bearing_a = np.degrees(np.abs(np.arctan2(la, fa)))
    bearing_b = np.degrees(np.abs(np.arctan2(out[:, 9], out[:, 8])))
    out[:, 22] = (bearing_b - bearing_a) / 45.0
    out[:, 23], out[:, 24] = a.stack_rank / 3.0, b.stack_rank / 3.0
    out[:, 25], out[:, 26] = a.stack_size / 3.0, b.stack_size / 3.0
    out[:, 27] = a.stack_rank == b.stack_rank
    return out.astype(np.float32)


def _norm_box(d: DetArrays) -> np.ndarray:
    size = np.stack([d.width, d.height, d.width, d.height], axis=1)
    return d.box.astype(np.float64) / size


def crop(image: np.ndarray, box, size: int = 32) -> np.ndarray:
    """The box's pixels of ``image`` (H, W, 3) resized to (size, size, 3) uint8, bilinear.

    The box (0-based float edges) is widened to whole pixels and clipped to the image; a box
    with no pixel inside the image gives zeros.
    """
    import cv2

    h, w = image.shape[:2]
    x1, y1, x2, y2 = (float(v) for v in box)
    c1, r1 = max(int(np.floor(x1)), 0), max(int(np.floor(y1)), 0)
    c2, r2 = min(int(np.ceil(x2)), w), min(int(np.ceil(y2)), h)
    if c2 <= c1 or r2 <= r1:
        return np.zeros((size, size, 3), np.uint8)
    patch = np.ascontiguousarray(image[r1:r2, c1:c2, :3])
    return cv2.resize(patch, (size, size), interpolation=cv2.INTER_LINEAR)


def crops(image: np.ndarray | None, boxes: np.ndarray, size: int = 32) -> np.ndarray:
    """(n, size, size, 3) uint8 crops of one image; zeros for every box when ``image`` is None."""
    out = np.zeros((len(boxes), size, size, 3), np.uint8)
    if image is not None:
        for i, box in enumerate(boxes):
            out[i] = crop(image, box, size)
    return out


def snapshot(d: DetArrays, n_classes_vocab: int, grid: int, scale_m: float) -> np.ndarray:
    """(C, grid, grid) float32 snapshot of ONE frame's detections ``d`` (see module doc)."""
    channels = 1 + n_classes_vocab + 2
    out = np.zeros((channels, grid, grid), np.float32)
    if len(d) == 0:
        return out
    cx = (d.box[:, 0] + d.box[:, 2]) / 2.0 / d.width
    cy = (d.box[:, 1] + d.box[:, 3]) / 2.0 / d.height
    col = np.clip((cx * grid).astype(np.int64), 0, grid - 1)
    row = np.clip((cy * grid).astype(np.int64), 0, grid - 1)
    fwd, left = own_offsets(d)
    np.add.at(out[0], (row, col), 1.0)
    np.add.at(out, (1 + d.cls, row, col), 1.0)
    np.add.at(out[-2], (row, col), (fwd / scale_m).astype(np.float32))
    np.add.at(out[-1], (row, col), (left / scale_m).astype(np.float32))
    count = np.maximum(out[0], 1.0)
    out[-2] /= count
    out[-1] /= count
    return out
