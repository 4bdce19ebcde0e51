"""GPS-RetinaNet: torchvision's RetinaNet with a third subnet for the camera-frame offset.

``GPSRetinaNet`` subclasses :class:`torchvision.models.detection.RetinaNet` and changes only
what it must:

* the head is :class:`~signhunter.detect.heads.GPSRetinaNetHead` (classification, box and GPS
  subnets); RetinaNet's own ``compute_loss`` computes the anchor matches (``matched_idxs``) and
  hands them to the head, which adds the ``"gps"`` term to the named losses;
* ``postprocess_detections`` also returns each kept detection's ``offsets`` (N, 2: forward_m,
  left_m, in metres);
* the transform resizes by one fixed factor (``input_scale``) instead of RetinaNet's
  min_size/max_size rule, so a training crop and a full frame are seen at the same pixel scale;
  boxes are mapped back to original pixels by torchvision's postprocess, offsets are not touched
  (metres are metres, whatever the image size);
* ``forward`` appends the two coordinate channels (normalised full-frame x and y, in [-1, 1]) to
  each 3-channel image; a 5-channel image (a crop from :mod:`signhunter.detect.data`) already
  carries them, computed from where it was cut from the frame.

Targets for training: ``boxes`` (N, 4, pixels of the given image), ``labels`` (N, int64, index in
``config.classes``), ``offsets`` (N, 2, metres).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torchvision.models.detection import _utils as det_utils
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.retinanet import RetinaNet
from torchvision.models.detection.transform import GeneralizedRCNNTransform, resize_boxes
from torchvision.ops import boxes as box_ops

from signhunter.detect.backbones import build_backbone
from signhunter.detect.config import DetectorConfig
from signhunter.detect.heads import GPSRetinaNetHead

IMAGE_MEAN = [0.485, 0.456, 0.406, 0.0, 0.0]  # the coordinate channels pass unchanged
IMAGE_STD = [0.229, 0.224, 0.225, 1.0, 1.0]


def coordinate_channels(
    height: int,
    width: int,
    x0: float = 0.0,
    y0: float = 0.0,
    full_width: float | None = None,
    full_height: float | None = None,
) -> torch.Tensor:
    """(2, height, width): each pixel centre's position in the full frame, scaled to [-1, 1].

    ``x0, y0`` is where this image (a crop) starts in the full frame of size
    ``full_width`` x ``full_height`` (default: the image is the full frame).
    """
    fw = float(full_width if full_width is not None else width)
    fh = float(full_height if full_height is not None else height)
    xs = (x0 + torch.arange(width, dtype=torch.float32) + 0.5) / fw * 2 - 1
    ys = (y0 + torch.arange(height, dtype=torch.float32) + 0.5) / fh * 2 - 1
    return torch.stack([xs[None, :].expand(height, width), ys[:, None].expand(height, width)])


class FixedScaleTransform(GeneralizedRCNNTransform):
    """Normalise, then resize by one fixed factor in training and inference alike."""

    def __init__(self, scale: float, size_divisible: int = 32):
        super().__init__(1, 1, IMAGE_MEAN, IMAGE_STD, size_divisible=size_divisible)
        self.scale = float(scale)

    def resize(self, image, target=None):
        if self.scale == 1.0:
            return image, target
        h, w = image.shape[-2:]
        image = F.interpolate(
            image[None],
            scale_factor=self.scale,
            mode="bilinear",
            recompute_scale_factor=True,
            align_corners=False,
        )[0]
        if target is not None:
            target = dict(target)
            for key in ("boxes", "ignore"):
                if key in target:
                    target[key] = resize_boxes(target[key], (h, w), image.shape[-2:])
        return image, target


def anchor_generator(config: DetectorConfig) -> AnchorGenerator:
    s = config.scales_per_octave
    sizes = tuple(
        tuple(int(round(base * 2 ** (k / s))) for k in range(s)) for base in config.anchor_sizes
    )
    return AnchorGenerator(sizes, (tuple(config.aspect_ratios),) * len(sizes))


class GPSRetinaNet(RetinaNet):
    """RetinaNet + GPS subnet, built from a :class:`DetectorConfig` (its ``classes`` fix K)."""

    def __init__(self, config: DetectorConfig):
        config = config.validate()
        if not config.classes:
            raise ValueError("DetectorConfig.classes is empty: the class list comes from the data")
        self.config = config
        backbone = build_backbone(config)
        anchors = anchor_generator(config)
        head = GPSRetinaNetHead(backbone.out_channels, config)
        super().__init__(
            backbone,
            len(config.classes),
            image_mean=IMAGE_MEAN,
            image_std=IMAGE_STD,
            anchor_generator=anchors,
            head=head,
            score_thresh=config.score_thresh,
            nms_thresh=config.nms_thresh,
            detections_per_img=config.detections_per_img,
            fg_iou_thresh=config.fg_iou_thresh,
            bg_iou_thresh=config.bg_iou_thresh,
            topk_candidates=config.topk_candidates,
        )
        self.transform = FixedScaleTransform(config.input_scale)

    @staticmethod
    def with_coordinates(image: torch.Tensor) -> torch.Tensor:
        """A 3-channel full frame with its coordinate channels; 5 channels pass as they are."""
        if image.shape[0] == 5:
            return image
        if image.shape[0] != 3:
            raise ValueError(f"expected a (3, H, W) or (5, H, W) image, got {tuple(image.shape)}")
        h, w = image.shape[-2:]
        coords = coordinate_channels(h, w).to(device=image.device, dtype=image.dtype)
        return torch.cat([image, coords], dim=0)

    def forward(self, images, targets=None):
        """As RetinaNet.forward; images are (3, H, W) full frames or (5, H, W) crops in [0, 1]."""
        return super().forward([self.with_coordinates(img) for img in images], targets)

    def compute_loss(self, targets, head_outputs, anchors):
        """RetinaNet's anchor matching, then anchors on an ``ignore`` box (a sign that the data
        does not box, a crowd) that would have been background are left out of the loss."""
        matched_idxs = []
        for anchors_per_image, tgt in zip(anchors, targets, strict=False):
            n = anchors_per_image.size(0)
            if tgt["boxes"].numel() == 0:
                matched = torch.full((n,), -1, dtype=torch.int64, device=anchors_per_image.device)
            else:
                matched = self.proposal_matcher(box_ops.box_iou(tgt["boxes"], anchors_per_image))
            ignore = tgt.get("ignore")
            if ignore is not None and ignore.numel():
                near = box_ops.box_iou(ignore, anchors_per_image).max(dim=0).values
                matched = torch.where(
                    (matched == -1) & (near >= self.config.bg_iou_thresh),
                    torch.full_like(matched, self.proposal_matcher.BETWEEN_THRESHOLDS),
                    matched,
                )
            matched_idxs.append(matched)
        return self.head.compute_loss(targets, head_outputs, anchors, matched_idxs)

    def postprocess_detections(self, head_outputs, anchors, image_shapes):
        # torchvision's RetinaNet.postprocess_detections, keeping each candidate's GPS output
        class_logits = head_outputs["cls_logits"]
        box_regression = head_outputs["bbox_regression"]
        gps_regression = head_outputs["gps_regression"]
        detections = []
        for index, image_shape in enumerate(image_shapes):
            boxes_all, scores_all, labels_all, gps_all = [], [], [], []
            for box_l, logit_l, gps_l, anchor_l in zip(
                [br[index] for br in box_regression],
                [cl[index] for cl in class_logits],
                [gr[index] for gr in gps_regression],
                anchors[index],
                strict=False,
            ):
                num_classes = logit_l.shape[-1]
                scores = torch.sigmoid(logit_l).flatten()
                keep = scores > self.score_thresh
                scores = scores[keep]
                topk_idxs = torch.where(keep)[0]
                num_topk = det_utils._topk_min(topk_idxs, self.topk_candidates, 0)
                scores, idxs = scores.topk(num_topk)
                topk_idxs = topk_idxs[idxs]
                anchor_idxs = torch.div(topk_idxs, num_classes, rounding_mode="floor")
                boxes = self.box_coder.decode_single(box_l[anchor_idxs], anchor_l[anchor_idxs])
                boxes_all.append(box_ops.clip_boxes_to_image(boxes, image_shape))
                scores_all.append(scores)
                labels_all.append(topk_idxs % num_classes)
                gps_all.append(gps_l[anchor_idxs])
            boxes = torch.cat(boxes_all)
            scores = torch.cat(scores_all)
            labels = torch.cat(labels_all)
            gps = torch.cat(gps_all)
            keep = box_ops.batched_nms(boxes, scores, labels, self.nms_thresh)
            keep = keep[: self.detections_per_img]
            detections.append(
                {
                    "boxes": boxes[keep],
                    "scores": scores[keep],
                    "labels": labels[keep],
                    "offsets": self.head.gps_head.decode(gps[keep]),
                }
            )
        return detections
