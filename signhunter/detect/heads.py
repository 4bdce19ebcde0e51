"""The three RetinaNet subnets: torchvision's classification and box heads, and the GPS head.

The classification and box heads are torchvision's, with the conv depth made configurable and
the classification loss made selectable (FLe or FL, :mod:`signhunter.detect.loss`). The GPS head
has the box head's shape (``head_convs`` x conv3x3 + norm + ReLU, then a 3x3 conv with 2 x A
outputs: ``forward_m``, ``left_m`` per anchor; paper, Methods, Fig. 2) and is trained with smooth
L1 against the matched annotation's camera-frame offset, exactly as the box head is trained
against the matched box (same ``matched_idxs``).

Why the GPS head sees the absolute image position (CoordConv): a sign's offset depends on its
bearing, i.e. where it sits in the *full* frame, not only on how it looks. A convolution is
translation invariant, and a training crop does not know where it was cut from, so the GPS
subnet's input is the pyramid features plus two channels holding the normalised full-frame
x and y of each cell (computed from the crop's origin; see model.py). The other two subnets get
the features alone.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F
from torchvision.models.detection.retinanet import (
    RetinaNetClassificationHead,
    RetinaNetRegressionHead,
)
from torchvision.ops import misc as misc_nn_ops

from signhunter.detect.backbones import groups
from signhunter.detect.config import DetectorConfig
from signhunter.detect.loss import classification_loss

COORD_CHANNELS = 2


def _head_norm(name: str):
    if name == "group":
        return lambda c: nn.GroupNorm(groups(c), c)
    if name == "batch":
        return nn.BatchNorm2d
    return None


def _convs(in_channels: int, channels: int, depth: int, norm) -> nn.Sequential:
    layers = []
    for i in range(depth):
        layers.append(
            misc_nn_ops.Conv2dNormActivation(
                in_channels if i == 0 else channels, channels, norm_layer=norm
            )
        )
    seq = nn.Sequential(*layers)
    for layer in seq.modules():  # torchvision's initialisation of the subnets
        if isinstance(layer, nn.Conv2d):
            nn.init.normal_(layer.weight, std=0.01)
            if layer.bias is not None:
                nn.init.zeros_(layer.bias)
    return seq


class ClassificationHead(RetinaNetClassificationHead):
    """torchvision's classification subnet with ``depth`` convs and a selectable loss."""

    def __init__(
        self,
        channels,
        num_anchors,
        num_classes,
        depth=4,
        norm="group",
        loss="fle",
        gamma=2.0,
        alpha=0.25,
    ):
        super().__init__(channels, num_anchors, num_classes, norm_layer=_head_norm(norm))
        self.conv = _convs(channels, channels, depth, _head_norm(norm))
        self.loss_name = loss
        self._loss = classification_loss(loss, gamma=gamma, alpha=alpha)

    def compute_loss(self, targets, head_outputs, matched_idxs):
        # torchvision's reduction (sum over valid anchors / number of foreground anchors,
        # mean over images), with the elementwise FL replaced by the selected one
        losses = []
        for tgt, logits, matched in zip(
            targets, head_outputs["cls_logits"], matched_idxs, strict=False
        ):
            fg = matched >= 0
            gt = torch.zeros_like(logits)
            gt[fg, tgt["labels"][matched[fg]]] = 1.0
            valid = matched != self.BETWEEN_THRESHOLDS
            losses.append(self._loss(logits[valid], gt[valid]).sum() / max(1, int(fg.sum())))
        return sum(losses) / max(1, len(targets))


class BoxHead(RetinaNetRegressionHead):
    """torchvision's box subnet with ``depth`` convs and smooth L1 (the paper's box loss)."""

    def __init__(self, channels, num_anchors, depth=4, norm="group", loss="smooth_l1"):
        super().__init__(channels, num_anchors, norm_layer=_head_norm(norm))
        self.conv = _convs(channels, channels, depth, _head_norm(norm))
        self._loss_type = loss


class GPSHead(nn.Module):
    """The GPS subnet: the box subnet's shape with 2 x A outputs, plus the coordinate input.

    Outputs are normalised offsets (metres / ``scale``); :meth:`decode` turns them into metres.
    """

    def __init__(self, channels, num_anchors, depth=4, norm="group", scale=20.0, coords=True):
        super().__init__()
        extra = COORD_CHANNELS if coords else 0
        self.coords = coords
        self.num_anchors = num_anchors
        self.scale = float(scale)
        self.conv = _convs(channels + extra, channels, depth, _head_norm(norm))
        first = channels if depth else channels + extra
        self.gps_reg = nn.Conv2d(first, num_anchors * 2, kernel_size=3, stride=1, padding=1)
        nn.init.normal_(self.gps_reg.weight, std=0.01)
        nn.init.zeros_(self.gps_reg.bias)

    def encode(self, offsets_m: torch.Tensor) -> torch.Tensor:
        return offsets_m / self.scale

    def decode(self, outputs: torch.Tensor) -> torch.Tensor:
        return outputs * self.scale

    def forward(self, features, coords):
        out = []
        for f, c in zip(features, coords, strict=False):
            x = torch.cat([f, c], dim=1) if self.coords else f
            x = self.gps_reg(self.conv(x))
            n, _, h, w = x.shape  # (N, 2A, H, W) -> (N, HWA, 2), as torchvision's box subnet
            out.append(x.view(n, -1, 2, h, w).permute(0, 3, 4, 1, 2).reshape(n, -1, 2))
        return torch.cat(out, dim=1)

    def compute_loss(self, targets, head_outputs, matched_idxs):
        """Smooth L1 on the matched annotations' offsets, per foreground anchor (like the boxes).

        Masked: an anchor matched to an annotation without a position (a box-only frame's
        offsets are NaN) adds nothing, and the mean is over the anchors that have one, so a
        box-only batch leaves the GPS subnet's gradients at zero."""
        losses = []
        for tgt, pred, matched in zip(
            targets, head_outputs["gps_regression"], matched_idxs, strict=False
        ):
            fg = torch.where(matched >= 0)[0]
            if fg.numel():
                offsets = tgt["offsets"][matched[fg]]
                fg = fg[torch.isfinite(offsets).all(dim=1)]
            if fg.numel() == 0:
                losses.append(pred.sum() * 0.0)
                continue
            target = self.encode(tgt["offsets"][matched[fg]].to(pred.dtype))
            losses.append(F.smooth_l1_loss(pred[fg], target, reduction="sum") / fg.numel())
        return sum(losses) / max(1, len(targets))


class GPSRetinaNetHead(nn.Module):
    """RetinaNetHead plus the GPS subnet, as a :class:`DetectorConfig` sets them (``channels``:
    the backbone's). Input: pyramid levels with the 2 coordinate channels appended
    (backbones.CoordPyramid); classification and box subnets see the features only."""

    def __init__(self, channels: int, config: DetectorConfig):
        super().__init__()
        self.channels = channels
        anchors, depth, norm = config.num_anchors, config.head_convs, config.head_norm
        loss = (config.loss, config.focal_gamma, config.focal_alpha)
        self.classification_head = ClassificationHead(
            channels, anchors, len(config.classes), depth, norm, *loss
        )
        self.regression_head = BoxHead(channels, anchors, depth, norm, config.box_loss)
        self.gps_head = GPSHead(
            channels, anchors, depth, norm, config.gps_scale, config.coord_channels
        )
        self.gps_weight = float(config.gps_weight)
        if depth == 0:  # no shared tower: keep the prior of the classification bias
            nn.init.constant_(
                self.classification_head.cls_logits.bias, -math.log((1 - 0.01) / 0.01)
            )

    def forward(self, x):
        feats = [f[:, : self.channels] for f in x]
        coords = [f[:, self.channels :] for f in x]
        return {
            "cls_logits": self.classification_head(feats),
            "bbox_regression": self.regression_head(feats),
            "gps_regression": self.gps_head(feats, coords),
        }

    def compute_loss(self, targets, head_outputs, anchors, matched_idxs):
        """The named losses: classification, bbox_regression and gps (weighted)."""
        return {
            "classification": self.classification_head.compute_loss(
                targets, head_outputs, matched_idxs
            ),
            "bbox_regression": self.regression_head.compute_loss(
                targets, head_outputs, anchors, matched_idxs
            ),
            "gps": self.gps_weight
            * self.gps_head.compute_loss(targets, head_outputs, matched_idxs),
        }
