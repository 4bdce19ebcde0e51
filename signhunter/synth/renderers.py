"""The synthetic catalogue's drawings as the crop classifier's renderers.

:func:`catalogue_renderers` hands :func:`signhunter.detect.train_classifier.train_classifier`
every catalogue face (:func:`.faces.render_face`, with its legend variants and wear) and every
look-alike kind of :mod:`.distractors` (billboards, licence plates, business signs, ...), so
that the classifier's training code draws nothing itself.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from signhunter.detect.classifier_crops import CropRenderers


def _face(code: str, height_px: int, rng: np.random.Generator) -> np.ndarray:
    from signhunter.synth.catalogue import get_class
    from signhunter.synth.faces import render_face

    return render_face(get_class(code), height_px, rng)


def _look_alike(kind: str, height_px: int, rng: np.random.Generator) -> np.ndarray:
    from signhunter.synth.distractors import render_distractor

    face, _, _ = render_distractor(kind, height_px, rng)
    return face


def catalogue_renderers() -> CropRenderers:
    """Every class of the catalogue and every look-alike kind, in their fixed orders."""
    from signhunter.synth.catalogue import class_codes
    from signhunter.synth.distractors import DISTRACTORS

    return CropRenderers(
        classes=tuple(class_codes()),
        face=_face,
        look_alikes={kind: partial(_look_alike, kind) for kind in DISTRACTORS},
    )
