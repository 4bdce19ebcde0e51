"""The crop classifier: names the class of each box of a class-agnostic detector.

Two stages instead of one dense head (docs/detector.md, "Two-stage default"): the detector finds
*signs* (one class, ``config.AGNOSTIC``), and this small CNN looks at a crop around each box and
says *which* sign. Input contract of :func:`crops_from_image`: an image as an (H, W, 3) uint8
array or a (3, H, W) float tensor in [0, 1] and boxes (N, 4) ``x1, y1, x2, y2`` as 0-based pixel
edges of that image (the detections table's convention).

Weights: ``classifier.safetensors`` and ``classifier.json`` (kind ``classifier`` in signhunter's
one model format, :mod:`signhunter.modelio`: the :class:`ClassifierConfig` with the class list,
the provenance: the exact training command and the held-out figures), written into the
detector's model folder; :func:`~signhunter.detect.weights.load_model` composes them with the
detector (:class:`~signhunter.detect.sign_detector.SignDetector`). Every problem with them
raises :class:`ModelError` with one line naming the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from signhunter.detect.config import ClassifierConfig
from signhunter.errors import ConfigError
from signhunter.modelio import NetworkInfo, load_weights, write_header, write_weights

__all__ = [
    "ClassifierConfig",
    "ClassifierInfo",
    "CropClassifier",
    "BACKGROUND",
    "background_index",
    "classify",
    "classify_and_refine",
    "refined_boxes",
    "crop_squares",
    "crops_from_image",
    "load_classifier",
    "save_classifier",
]

KIND = "classifier"  # its header's kind (signhunter.modelio)
WEIGHTS_FILE = "classifier.safetensors"
CONFIG_FILE = "classifier.json"
# The class of crops that are no sign (look-alikes, clutter): trained on hard negatives, it lets
# the classifier veto a detector's false positive (see detect.stage and docs/detector.md).
BACKGROUND = "not-a-sign"


class CropClassifier(nn.Module):
    """conv3x3 + BN + ReLU blocks (2x2 max-pooling between them), global average pooling,
    dropout, linear to ``len(config.classes)``. Input: (N, 3, S, S) in [0, 1], S = crop_px.

    About 0.25 M parameters and 20 M multiply-adds a 40 px crop with the default widths, so one
    CPU core classifies hundreds of crops a second (tests/detect/test_classifier.py times it).
    """

    def __init__(self, config: ClassifierConfig):
        super().__init__()
        config = config.validate()
        if not config.classes:
            raise ConfigError("the crop classifier needs a class list")
        self.config = config
        layers: list[nn.Module] = []
        c_in = 3
        for i, c_out in enumerate(config.widths):
            if i:
                layers.append(nn.MaxPool2d(2))
            layers += [
                nn.Conv2d(c_in, c_out, 3, padding=1, bias=False),
                nn.BatchNorm2d(c_out),
                nn.ReLU(inplace=True),
            ]
            c_in = c_out
        self.features = nn.Sequential(*layers)
        self.dropout = nn.Dropout(config.dropout)
        self.fc = nn.Linear(c_in, len(config.classes))
        if config.box_head:
            # flattened, not pooled: where the sign's edges are is what a box needs
            self.box_fc = nn.Linear(c_in * config.feature_px**2, 4)
            nn.init.zeros_(self.box_fc.weight)
            with torch.no_grad():  # start from "the box is the crop square's own box"
                inner = 0.5 / (1 + 2 * config.context)
                self.box_fc.bias.copy_(
                    torch.tensor([0.5 - inner, 0.5 - inner, 0.5 + inner, 0.5 + inner])
                )

    def forward(self, crops: torch.Tensor) -> torch.Tensor:
        """Class logits (N, len(classes))."""
        return self.forward_all(crops)[0]

    def forward_all(self, crops: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """``(class logits (N, len(classes)), boxes (N, 4) or None)``: the box head's
        ``x1, y1, x2, y2`` as shares of the crop square (None without a box head)."""
        x = self.features((crops - 0.5) / 0.25)  # fixed centring; BN does the rest
        logits = self.fc(self.dropout(x.mean(dim=(2, 3))))
        if not self.config.box_head:
            return logits, None
        return logits, self.box_fc(x.flatten(1))


def crop_squares(boxes: np.ndarray, context: float) -> np.ndarray:
    """(N, 4) square crop windows ``x1, y1, x2, y2``: the box centre, side max(w, h) * (1 + 2 *
    context), at least 1 px (a box a few pixels tall still gives a crop)."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    cx, cy = (b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2
    side = np.maximum(np.maximum(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]), 0.0)
    half = np.maximum(side * (1 + 2 * context), 1.0) / 2
    return np.stack([cx - half, cy - half, cx + half, cy + half], axis=1)


def _as_chw_float(image) -> torch.Tensor:
    if isinstance(image, torch.Tensor):
        img = image
        if img.dim() != 3 or img.shape[0] < 3:
            raise ValueError(f"expected a (3, H, W) image tensor, got {tuple(img.shape)}")
        img = img[:3]
        return img.float() if not img.is_floating_point() else img
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] < 3:
        raise ValueError(f"expected an (H, W, 3) image array, got {arr.shape}")
    img = torch.from_numpy(np.ascontiguousarray(arr[:, :, :3])).permute(2, 0, 1)
    return img.float().div_(255.0) if arr.dtype == np.uint8 else img.float()


def resample(images: torch.Tensor, windows, size: int) -> torch.Tensor:
    """(K, 3, size, size) crops of ``windows`` (K, 5: batch index, x1, y1, x2, y2 in pixel-edge
    coordinates of ``images`` (B, 3, H, W)). torchvision's ``roi_align`` with ``aligned=True``
    (pixel i's centre at i + 0.5): bilinear samples, averaged ``ceil(side / size)`` to a bin per
    axis, so a large box is area-averaged instead of aliased; outside the image is black (0)."""
    from torchvision.ops import roi_align

    win = torch.as_tensor(windows, dtype=images.dtype, device=images.device).reshape(-1, 5)
    if len(win) == 0:
        return images.new_zeros((0, images.shape[1], size, size))
    return roi_align(images, win, (size, size), 1.0, -1, True)


CLASSIFY_CHUNK = 16  # crops a forward pass of the classifier takes, always (_forward_chunked)


def crops_from_image(image, boxes, config: ClassifierConfig) -> torch.Tensor:
    """(N, 3, S, S) float crops in [0, 1], S = ``config.crop_px``, of ``boxes`` (N, 4, 0-based
    pixel edges) in ``image`` ((H, W, 3) uint8 array or (3, H, W) float tensor in [0, 1]).

    Each crop is the square of :func:`crop_squares` around the box centre; the part outside the
    frame is padded with black, so a box at the border keeps its place in its crop.
    """
    img = _as_chw_float(image)
    sq = torch.from_numpy(crop_squares(boxes, config.context))
    win = torch.cat([torch.zeros(len(sq), 1, dtype=sq.dtype), sq], dim=1)
    return resample(img[None], win, config.crop_px).clamp_(0.0, 1.0)


def classify(
    model: CropClassifier, crops: torch.Tensor
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(labels, probs, sign_probs)`` of each crop: the most likely *sign* class index (int64),
    its probability given that the crop is a sign, and the probability that it is one
    (float32). A classifier without the :data:`BACKGROUND` class says every crop is a sign
    (``sign_probs`` 1, ``probs`` the plain softmax maximum)."""
    return classify_and_refine(model, crops)[:3]


def _forward_chunked(model: CropClassifier, crops: torch.Tensor):
    """``model.forward_all`` over chunks of exactly :data:`CLASSIFY_CHUNK` crops, the last one
    padded with black crops (their outputs dropped). The kernels a CPU library picks depend on
    the batch's size (on two cores, 5 crops and 16 give results 4e-6 apart), so a crop scored
    in a batch of any other size could come out otherwise; at one fixed size its score is its
    own, whatever else the frame holds, and ``detect`` at one cut keeps the very boxes of a
    pass at a lower one (:mod:`signhunter.detect.sightings`)."""
    n = len(crops)
    pad = -n % CLASSIFY_CHUNK
    if pad:
        crops = torch.cat([crops, crops.new_zeros((pad, *crops.shape[1:]))])
    parts = [model.forward_all(c) for c in crops.split(CLASSIFY_CHUNK)]
    logits = torch.cat([p[0] for p in parts])[:n]
    rel = None if parts[0][1] is None else torch.cat([p[1] for p in parts])[:n]
    return logits, rel


def classify_and_refine(model: CropClassifier, crops: torch.Tensor):
    """:func:`classify` plus the box head's boxes, (N, 4) float32 shares of each crop square
    (None for a classifier without a box head; see :func:`refined_boxes`)."""
    if len(crops) == 0:
        empty = np.zeros(0, np.float32)
        boxes = np.zeros((0, 4), np.float32) if model.config.box_head else None
        return np.zeros(0, np.int64), empty, empty, boxes
    was = model.training
    model.eval()
    try:
        with torch.inference_mode():
            dev = next(model.parameters()).device
            logits, rel = _forward_chunked(model, crops.to(dev))
            p = torch.softmax(logits.float(), dim=1)
    finally:
        model.train(was)
    bg = background_index(model.config.classes)
    if bg is None:
        sign = torch.ones(len(p))
    else:
        sign = (1.0 - p[:, bg]).clamp_min(1e-12)
        p = p.clone()
        p[:, bg] = -1.0  # never the label
    prob, idx = p.max(dim=1)
    prob = (prob / sign).clamp(0.0, 1.0)
    return (
        idx.cpu().numpy().astype(np.int64),
        prob.cpu().numpy().astype(np.float32),
        sign.cpu().numpy().astype(np.float32),
        None if rel is None else rel.float().cpu().numpy(),
    )


def refined_boxes(boxes: np.ndarray, rel: np.ndarray, context: float) -> np.ndarray:
    """Image-pixel boxes from the box head's shares ``rel`` of the crop squares of ``boxes``
    (:func:`crop_squares`); a refined box never has a side under 1 px."""
    sq = crop_squares(boxes, context)
    side = (sq[:, 2] - sq[:, 0])[:, None]
    out = np.concatenate([sq[:, :2], sq[:, :2]], axis=1) + np.asarray(rel, np.float64) * side
    x1, x2 = np.minimum(out[:, 0], out[:, 2] - 1), np.maximum(out[:, 2], out[:, 0] + 1)
    y1, y2 = np.minimum(out[:, 1], out[:, 3] - 1), np.maximum(out[:, 3], out[:, 1] + 1)
    return np.stack([x1, y1, x2, y2], axis=1)


def background_index(classes) -> int | None:
    """Where :data:`BACKGROUND` sits in a class list, or None."""
    classes = tuple(classes)
    return classes.index(BACKGROUND) if BACKGROUND in classes else None


# --- weights ------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClassifierInfo(NetworkInfo):
    """What ``classifier.json`` says (``config``: its :class:`ClassifierConfig`)."""


def has_classifier(model_dir: str | Path) -> bool:
    """Whether the folder holds either classifier file (a half-written one is then an error)."""
    d = Path(model_dir)
    return (d / WEIGHTS_FILE).exists() or (d / CONFIG_FILE).exists()


def save_classifier(model: CropClassifier, out_dir: str | Path, provenance: dict | None = None):
    """Write ``classifier.safetensors`` then ``classifier.json`` into ``out_dir``, atomically."""
    out = Path(out_dir)
    write_weights(out / WEIGHTS_FILE, model.state_dict(), KIND)
    write_header(out / CONFIG_FILE, KIND, {"config": model.config.to_dict()}, provenance)
    return out


def read_classifier_info(model_dir: str | Path) -> ClassifierInfo:
    """The checked ``classifier.json`` of a model folder (no tensors loaded)."""
    return ClassifierInfo.read(model_dir, CONFIG_FILE, KIND, ClassifierConfig)


def load_classifier(model_dir: str | Path, device: str = "cpu"):
    """``(CropClassifier in eval mode, ClassifierInfo)``; ModelError (one line) when a file is
    missing, corrupt, of another version, or does not fit the configuration."""
    info = read_classifier_info(model_dir)
    model = load_weights(
        CropClassifier(info.config), Path(model_dir) / WEIGHTS_FILE, "classifier weights"
    )
    return model.eval().to(torch.device(device)), info
