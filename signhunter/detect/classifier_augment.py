"""Augmenting the crop classifier's training canvases, and the draws of its epochs.

**Augmentation mimics the detector's box noise:** the crop's centre moves by up to
``centre_jitter`` (10 %) of the box's width / height and its side is scaled by
1 +- ``size_jitter`` (15 %); then brightness / contrast, Gaussian blur (far signs), JPEG
re-encoding at quality 20-80 and pixel noise. No mirroring: it turns a left-turn sign into a
right-turn one. **Class balance:** an epoch draws crops with probability ~ count(class) **
-``power`` (:func:`balanced_weights`).
"""

from __future__ import annotations

import numpy as np

from signhunter.detect.classifier_crops import CANVAS
from signhunter.detect.config import ClassifierConfig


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
