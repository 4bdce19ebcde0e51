"""Real street photographs as the backdrop of synthetic frames (``synth --backgrounds DIR``).

The camera model still places every sign (so its GPS truth holds); only the world around it
comes from a photograph: the frame starts as a photograph resized to cover the frame and cut
to it, and the signs, their posts and plates are drawn into it, then made to look as if the
same camera had taken them:

* **lighting and shadow**: the drawn pixels are scaled by the photograph's own brightness around
  them (its luminance blurred over about 1/20 of the frame, relative to a mid-grey) and by its
  colour cast (grey-world: each channel's mean over the mean of all), so a sign in a dark
  hedge is dark and one in the sun is bright; the renderer's own shade of signs stays;
* **blur**: a Gaussian whose sigma grows as the photograph is less sharp (its mean gradient
  magnitude against a sharp reference), never below the drawing's own anti-aliasing;
* **sensor noise**: Gaussian noise of the photograph's own level, estimated by Immerkaer's
  method (J. Immerkaer, *Fast noise variance estimation*, CVIU 1996);
* **exposure and JPEG**: the frame is re-encoded at a JPEG quality drawn from 55-92, so the
  drawn signs carry block artefacts like the photograph's.

What the drawing covers is found by the two-backdrop trick: the sign layer is drawn once over
black and once over white; where they differ the layer is transparent, so colour and alpha come
out exact for anti-aliased edges.

Signs already in a photograph: a box-only set (GTSDB, COCO, YOLO, VOC) brings its boxes, which
become box-only annotations of the frame (no position: they train the boxes, never the GPS
term, and are never background); a box that a drawn sign covers by half or more is dropped.
A folder of plain photographs has no boxes: use one only where its pictures hold no sign.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from signhunter.errors import InputError

MID_GREY = 118.0  # luminance at which the drawn signs keep their own brightness
SHARP_GRADIENT = 14.0  # mean gradient magnitude of a sharp street photograph (8-bit)
COVERED = 0.5  # a photograph's box this much under drawn signs is no longer annotated


@dataclass
class BackgroundSet:
    """Photographs to draw frames into, with the signs each already holds (boxes in its pixels)."""

    paths: list[Path]
    boxes: list[np.ndarray]  # (n, 4) float32 per photograph
    labels: list[list[str]]
    ignore: list[np.ndarray] = field(default_factory=list)  # (n,) bool per photograph

    def __len__(self) -> int:
        return len(self.paths)


def load_backgrounds(folder: str | Path) -> BackgroundSet:
    """The photographs under ``folder``: a box-only set or any survey with its boxes, or a
    plain folder of images (searched recursively). InputError when there is none."""
    from signhunter.io.boxsets import ignored
    from signhunter.io.images import IMAGE_SUFFIXES, is_image_name
    from signhunter.io.naming import natural_key
    from signhunter.io.segments import find_segments, read_survey

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("--backgrounds: not a folder of photographs", folder)
    try:
        survey = read_survey(find_segments([folder]))
    except InputError:
        survey = None
    if survey is not None and len(survey.frames):
        ann = {k: g for k, g in survey.annotations.groupby(["segment", "image"], sort=False)}
        paths, boxes, labels, ignore = [], [], [], []
        for seg, image in survey.frames[["segment", "image"]].itertuples(index=False):
            g = ann.get((seg, image))
            paths.append(Path(survey.roots[seg]) / image)
            if g is None:
                boxes.append(np.zeros((0, 4), np.float32))
                labels.append([])
                ignore.append(np.zeros(0, bool))
                continue
            boxes.append(g[["x1", "y1", "x2", "y2"]].to_numpy(np.float32))
            labels.append([str(v) for v in g["label"]])
            ignore.append(ignored(g))
        return BackgroundSet(paths, boxes, labels, ignore)
    found = sorted(
        (p for p in folder.rglob("*") if p.is_file() and is_image_name(p.name, IMAGE_SUFFIXES)),
        key=lambda p: natural_key(str(p.relative_to(folder))),
    )
    if not found:
        raise InputError("--backgrounds: no photographs found (.jpg, .jpeg, .png)", folder)
    n = len(found)
    return BackgroundSet(
        found,
        [np.zeros((0, 4), np.float32)] * n,
        [[] for _ in range(n)],
        [np.zeros(0, bool)] * n,
    )


def cover(image: np.ndarray, boxes: np.ndarray, width: int, height: int, rng):
    """``image`` scaled to cover ``width x height`` and cut to it at a random offset (its boxes
    mapped along, clipped, and dropped when less than half stays in)."""
    h, w = image.shape[:2]
    s = max(width / w, height / h)
    nw, nh = max(width, int(round(w * s))), max(height, int(round(h * s)))
    img = cv2.resize(image, (nw, nh), interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
    x0 = int(rng.integers(0, nw - width + 1))
    y0 = int(rng.integers(0, nh - height + 1))
    out = np.ascontiguousarray(img[y0 : y0 + height, x0 : x0 + width])
    b = boxes.astype(np.float64) * s - np.array([x0, y0, x0, y0])
    area = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    c = np.clip(b, 0, [width, height, width, height])
    inside = (c[:, 2] - c[:, 0]) * (c[:, 3] - c[:, 1])
    keep = (inside >= 0.5 * np.maximum(area, 1e-9)) & (c[:, 2] > c[:, 0]) & (c[:, 3] > c[:, 1])
    return out, c.astype(np.float32), keep


def noise_sigma(gray: np.ndarray) -> float:
    """Immerkaer's estimate of the standard deviation of white noise in a grey image."""
    k = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)
    r = cv2.filter2D(gray.astype(np.float32), -1, k)[1:-1, 1:-1]
    h, w = r.shape
    return float(np.sqrt(np.pi / 2) * np.abs(r).sum() / (6.0 * w * h))


@dataclass(frozen=True)
class PhotoLook:
    """What a photograph's camera did: local brightness, colour cast, blur and noise."""

    gain: np.ndarray  # (H, W) float32: local brightness relative to MID_GREY, bounded
    cast: np.ndarray  # (3,) float32 grey-world channel gains
    blur_sigma: float
    noise: float


def photo_look(photo: np.ndarray) -> PhotoLook:
    """Measure :class:`PhotoLook` of an RGB uint8 photograph."""
    gray = cv2.cvtColor(photo, cv2.COLOR_RGB2GRAY)
    H, W = gray.shape
    small = cv2.resize(gray, (max(8, W // 16), max(8, H // 16)), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small.astype(np.float32), (0, 0), max(1.0, small.shape[1] / 20 / 2))
    local = cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)
    gain = np.clip((local / MID_GREY) ** 0.7, 0.35, 1.3).astype(np.float32)
    means = photo.reshape(-1, 3).mean(axis=0).astype(np.float32) + 1.0
    cast = np.clip((means / means.mean()) ** 0.5, 0.8, 1.25).astype(np.float32)
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
    sharp = float(np.mean(np.hypot(gx, gy))) / 4.0  # Sobel's gain of 4 per unit gradient
    blur = float(np.clip(0.35 + 0.9 * (1.0 - sharp / SHARP_GRADIENT), 0.35, 1.25))
    return PhotoLook(gain, cast, blur, float(np.clip(noise_sigma(gray), 0.5, 12.0)))


def matte(over_black: np.ndarray, over_white: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(colour, alpha)`` of a layer drawn once over black and once over white."""
    a = 1.0 - (over_white.astype(np.float32) - over_black.astype(np.float32)).mean(axis=2) / 255.0
    a = np.clip(a, 0.0, 1.0)
    colour = over_black.astype(np.float32) / np.maximum(a, 1e-3)[..., None]
    return np.clip(colour, 0, 255), a


def composite(photo: np.ndarray, colour: np.ndarray, alpha: np.ndarray, rng) -> np.ndarray:
    """The drawn layer put into ``photo`` with the photograph's look (module docstring), then
    the frame JPEG re-encoded at a quality of 55-92."""
    look = photo_look(photo)
    layer = colour * look.gain[..., None] * look.cast[None, None, :]
    a = alpha
    if look.blur_sigma > 0.4:
        layer = cv2.GaussianBlur(layer * a[..., None], (0, 0), look.blur_sigma)
        a = cv2.GaussianBlur(a, (0, 0), look.blur_sigma)
        layer = layer / np.maximum(a, 1e-3)[..., None]
    layer = layer + rng.normal(0.0, look.noise, size=layer.shape).astype(np.float32)
    out = photo.astype(np.float32) * (1 - a[..., None]) + np.clip(layer, 0, 255) * a[..., None]
    out = np.clip(out, 0, 255).astype(np.uint8)
    quality = int(rng.integers(55, 93))
    ok, buf = cv2.imencode(".jpg", out[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)[:, :, ::-1].copy() if ok else out


def photo_objects(boxes, labels, ignore, keep, alpha, photo_name: str) -> list[dict]:
    """The photograph's own signs as box-only annotation objects of the frame: those in the
    frame, not ignore boxes, and less than :data:`COVERED` under drawn signs."""
    out = []
    for k, (b, lab) in enumerate(zip(boxes, labels, strict=True)):
        if not keep[k] or (len(ignore) and ignore[k]):
            continue
        x1, y1, x2, y2 = (int(round(v)) for v in b)
        if x2 <= x1 or y2 <= y1 or float(alpha[y1:y2, x1:x2].mean()) >= COVERED:
            continue
        out.append(
            {
                "sign_id": f"{photo_name}#{k}",
                "label": lab,
                "x1": float(b[0]),
                "y1": float(b[1]),
                "x2": float(b[2]),
                "y2": float(b[3]),
                "lat": None,
                "lon": None,
                "side": "unknown",
                "assembly": False,
                "distance_m": None,
            }
        )
    return out
