from __future__ import annotations

import numpy as np

from signhunter.synth.config import SynthConfig
from signhunter.synth.generate import simulate


def _frames(cfg):
    return [(sv, fr) for sv, fr in simulate(cfg, render=True)]


def test_frames_are_drawn_at_the_asked_size_and_repeat_exactly():
    cfg = SynthConfig(segments=1, frames=3, seed=9, width=320, height=180, environment="town")
    a, b = _frames(cfg), _frames(cfg)
    for (_, fa), (_, fb) in zip(a, b, strict=True):
        assert fa.image.shape == (180, 320, 3) and fa.image.dtype == np.uint8
        assert np.array_equal(fa.image, fb.image)
        assert fa.image.std() > 10  # sky, ground, road: not a flat picture


def test_annotated_boxes_hold_a_drawn_sign(monkeypatch):
    """The same frames drawn again without the sign faces (same randomness) differ inside
    every annotated box: the box is where a face was drawn, not a guess near it."""
    import signhunter.synth.generate as generate

    cfg = SynthConfig(segments=3, frames=8, seed=1, width=640, height=360)
    drawn = _frames(cfg)
    build = generate.build_scene

    def faceless(*args):
        scene = build(*args)
        scene.prims[:] = [p for p in scene.prims if not (p.texture and p.texture[0] == "face")]
        return scene

    monkeypatch.setattr(generate, "build_scene", faceless)
    blank = _frames(cfg)
    checked = 0
    for (_, fr), (_, fb) in zip(drawn, blank, strict=True):
        changed = np.abs(fr.image.astype(int) - fb.image.astype(int)).max(axis=2) > 12
        for o in fr.objects:
            x1, y1, x2, y2 = (int(round(o[k])) for k in ("x1", "y1", "x2", "y2"))
            if x2 - x1 < 6 or y2 - y1 < 6:
                continue
            assert changed[y1:y2, x1:x2].mean() > 0.3, (o["label"], (x1, y1, x2, y2))
            checked += 1
    assert checked >= 10
