"""What ``detect`` runs: one module composed of the detector, its crop classifier and its size
prior, as a model folder holds them (:func:`signhunter.detect.weights.load_model`).

- ``detector``: the :class:`~signhunter.detect.model.GPSRetinaNet` (boxes, scores, offsets);
- ``classifier``: the :class:`~signhunter.detect.classifier.CropClassifier` that names each box
  of a class-agnostic detector (None for a detector that names its own classes);
- ``range_model``: the :class:`~signhunter.detect.ranging.RangeModel` (``range.json``) the
  offsets may lean on (None without one). Plain data, not a network.

The parts are registered submodules, so ``.to(device)``, ``.eval()`` and ``parameters()`` reach
every network; each part keeps its own weights file. Calling the module runs the detector and,
for two stages, crops every image's boxes and classifies them in one batch (:func:`relabel`).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn


class SignDetector(nn.Module):
    """The detector, an optional crop classifier and an optional size prior, as one module."""

    def __init__(self, detector: nn.Module, classifier: nn.Module | None = None, range_model=None):
        super().__init__()
        if isinstance(detector, SignDetector):
            raise TypeError("a SignDetector's detector is a GPSRetinaNet, got a SignDetector")
        self.detector = detector
        self.classifier = classifier
        self.range_model = range_model

    @property
    def config(self):
        """The detector's :class:`~signhunter.detect.config.DetectorConfig`."""
        return self.detector.config

    @property
    def two_stage(self) -> bool:
        return self.classifier is not None

    @property
    def classes(self) -> tuple[str, ...]:
        """The label strings of the output's ``labels``: the classifier's with two stages."""
        source = self.classifier if self.classifier is not None else self.detector
        return tuple(source.config.classes)

    def forward(self, images: list[torch.Tensor]) -> list[dict]:
        """The detector's outputs for ``images`` ((3, H, W) floats in [0, 1]); with a classifier
        relabelled (:func:`relabel`)."""
        outputs = self.detector(images)
        if self.classifier is not None:
            outputs = relabel(images, outputs, self.classifier)
        return outputs


def as_sign_detector(model) -> SignDetector:
    """``model`` itself when it is a :class:`SignDetector`, else a detector alone wrapped."""
    return model if isinstance(model, SignDetector) else SignDetector(model)


def relabel(images, outputs, classifier) -> list[dict]:
    """Each image's boxes cropped and classified in one batch: ``labels`` become the
    classifier's, ``scores`` det x sign x class probability, the factors kept (``det_scores``,
    ``class_scores``, ``sign_scores``; ``keep_scores`` = det x sign is what the threshold cuts),
    and the box head's boxes (where it has one) replace the detector's, inside the frame."""
    from signhunter.detect.classifier import classify_and_refine, crops_from_image, refined_boxes

    relabelled = []
    for img, out in zip(images, outputs, strict=True):
        boxes = out["boxes"].detach().cpu().numpy()
        crops = crops_from_image(img, boxes, classifier.config)
        idx, prob, sign, rel = classify_and_refine(classifier, crops)
        det = out["scores"].detach().cpu().float()
        cls, sgn = torch.from_numpy(prob), torch.from_numpy(sign)
        if rel is not None:
            h, w = img.shape[-2:]
            new = refined_boxes(boxes, rel, classifier.config.context)
            new[:, [0, 2]] = new[:, [0, 2]].clip(0, w)
            new[:, [1, 3]] = new[:, [1, 3]].clip(0, h)
            out = dict(out, boxes=torch.from_numpy(new.astype(np.float32)))
        relabelled.append(
            dict(
                out,
                labels=torch.from_numpy(idx),
                scores=det * sgn * cls,
                det_scores=det,
                class_scores=cls,
                sign_scores=sgn,
                keep_scores=det * sgn,
            )
        )
    return relabelled
