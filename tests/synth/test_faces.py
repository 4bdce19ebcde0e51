"""Sign faces, backs and distractors: outlines, determinism, distinctness, sizes, speed."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from signhunter.errors import ConfigError
from signhunter.synth.catalogue import catalogue, get_class
from signhunter.synth.distractors import DISTRACTORS, SIZES, render_distractor
from signhunter.synth.drawing import SHAPE_NAMES, outline_area_fraction, outline_mask
from signhunter.synth.faces import face_size, render_back, render_face

R2 = math.sqrt(2)
L_BLADE, T_BLADE = 48.0, 9.0  # crossbuck blade length and width (in)

# Area of each outline over its bounding box, as arithmetic (w x h box):
EXPECTED_FRACTION = {
    "octagon": 1 - (2 - R2) ** 2 / 2,  # four corner triangles with legs s/(2+sqrt2)
    "diamond": 1 / 2,
    "circle": math.pi / 4,
    "triangle": 1 / 2,  # yield, point down
    "pentagon": 1 - 2 * (1 / 2 * 1 / 2 * 1 / 2),  # two corner triangles of w/2 x h/2
    "pennant": 1 / 2,
    # two blades L x t crossing at 90 deg, overlap t^2; the box side is (L + t)/sqrt2
    "crossbuck": (2 * L_BLADE * T_BLADE - T_BLADE**2) / ((L_BLADE + T_BLADE) ** 2 / 2),
}


def _composite(rgba: np.ndarray, n: int = 48) -> np.ndarray:
    x = cv2.resize(rgba, (n, n), interpolation=cv2.INTER_AREA).astype(np.float32)
    a = x[..., 3:] / 255
    return (x[..., :3] * a + 128 * (1 - a)).ravel()


@pytest.fixture(scope="module")
def faces():
    return {c.code: render_face(c, 96) for c in catalogue()}


@pytest.fixture(scope="module")
def pair_diffs(faces):
    codes = list(faces)
    f = np.stack([_composite(faces[c]) for c in codes])
    d = np.stack([np.abs(f - f[i]).mean(1) for i in range(len(f))])
    return codes, d


def test_every_class_renders_with_its_aspect(faces):
    for c in catalogue():
        img = faces[c.code]
        assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 4
        h, w = img.shape[:2]
        assert h == 96
        assert w == round(96 * c.width_m / c.height_m)
        assert (w, h) == face_size(c, 96)
        assert img[..., 3].max() == 255
        if c.shape != "rectangle":  # only rounded rectangles fill (almost) their whole box
            assert img[..., 3].min() == 0
    for c in catalogue():  # tiny and large sizes too
        assert render_face(c, 6).shape[0] == 6
        assert render_face(c, 300).shape[0] == 300


@pytest.mark.parametrize("shape", sorted(EXPECTED_FRACTION))
def test_alpha_covers_the_shape_area(shape):
    w = h = 128
    if shape == "triangle":
        h = round(128 * math.sqrt(3) / 2)
    if shape == "pennant":
        w, h = 128, 96
    m = outline_mask(shape, w, h)
    assert m.mean() / 255 == pytest.approx(EXPECTED_FRACTION[shape], abs=0.006)
    assert outline_area_fraction(shape, w, h) == pytest.approx(EXPECTED_FRACTION[shape], abs=2e-3)


def test_alpha_of_rectangles_and_shields():
    w, h, r = 128, 160, 0.06 * 128  # rounded corners of radius 6 % of the short side
    m = outline_mask("rectangle", w, h)
    assert m.mean() / 255 == pytest.approx(1 - (4 - math.pi) * r**2 / (w * h), abs=0.002)
    m = outline_mask("shield_interstate", 128, 128)
    assert m.mean() / 255 == pytest.approx(outline_area_fraction("shield_interstate", 128, 128),
                                           abs=0.005)  # fmt: skip
    # a face's alpha is its shape's outline
    for code in ("R1-1", "W11-2", "R1-2", "S1-1", "R15-1", "M1-1"):
        c = get_class(code)
        img = render_face(c, 128)
        frac = outline_area_fraction(c.shape, img.shape[1], img.shape[0])
        assert img[..., 3].mean() / 255 == pytest.approx(frac, abs=0.006), code


def test_unknown_shape_is_an_error():
    assert "octagon" in SHAPE_NAMES
    with pytest.raises(ConfigError, match="expected one of"):
        outline_mask("hexagon", 10, 10)


def test_deterministic_without_rng_and_with_a_seed():
    for code in ("R1-1", "M1-4", "D3-1", "W11-2"):
        c = get_class(code)
        assert np.array_equal(render_face(c, 80), render_face(c, 80))
        a = render_face(c, 80, np.random.default_rng(7))
        b = render_face(c, 80, np.random.default_rng(7))
        assert np.array_equal(a, b)
        assert not np.array_equal(a, render_face(c, 80))  # wear changes the face
        # the outline does not change with wear
        assert np.array_equal(a[..., 3], render_face(c, 80)[..., 3])


def test_rng_picks_route_numbers():
    """A seeded face carries one of the shield's legends (the canonical one or a variant),
    each of them over a few seeds: every worn face is nearest to the clean face of its legend."""
    c = get_class("M1-4")
    legends = (c.legend, *c.variants)
    clean = {
        legend: render_face(dataclasses.replace(c, legend=legend, variants=()), 64)[..., :3].astype(
            int
        )
        for legend in legends
    }
    assert len({v.tobytes() for v in clean.values()}) == len(legends)  # numbers drawn apart
    nearest = set()
    for s in range(24):
        face = render_face(c, 64, np.random.default_rng(s))[..., :3].astype(int)
        nearest.add(min(legends, key=lambda legend: np.abs(face - clean[legend]).sum()))
    assert nearest == set(legends)


def test_distinct_classes_differ(pair_diffs):
    codes, d = pair_diffs
    iu = np.triu_indices(len(codes), 1)
    # mean absolute difference (0..255) of 48 x 48 composites on grey: every pair differs
    assert d[iu].min() > 1.5
    assert np.median(d[iu]) > 40


@pytest.mark.parametrize(
    "a, b",
    [("M3-1", "M3-3"), ("M3-2", "M3-4"), ("M3-1", "M3-2"), ("R2-140", "R2-125"),
     ("R2-135", "R2-165")],
)  # fmt: skip
def test_near_identical_pairs_are_close(pair_diffs, a, b):
    codes, d = pair_diffs
    i, j = codes.index(a), codes.index(b)
    iu = np.triu_indices(len(codes), 1)
    assert 1.5 < d[i, j] < np.median(d[iu]) / 3


def test_route_shields_with_other_numbers_are_close(pair_diffs):
    codes, d = pair_diffs
    c = get_class("M1-4")
    a = _composite(render_face(c, 96))
    b = _composite(render_face(dataclasses.replace(c, legend=c.variants[0]), 96))
    iu = np.triu_indices(len(codes), 1)
    assert 0 < np.abs(a - b).mean() < np.median(d[iu]) / 3
    # the arrow plaques share a plate and differ only in the arrow's direction
    assert d[codes.index("M6-1"), codes.index("M6-3")] < np.median(d[iu])


def test_back_is_grey_with_the_mirrored_outline():
    for code in ("R1-1", "W1-6", "M1-1"):
        c = get_class(code)
        back = render_back(c, 90)
        face = render_face(c, 90)
        assert back.shape == face.shape and back.dtype == np.uint8
        assert np.array_equal(back[..., 3], face[..., 3][:, ::-1])
        rgb = back[..., :3][back[..., 3] == 255].astype(int)
        assert np.abs(rgb - rgb.mean(1, keepdims=True)).max() < 12  # grey: channels agree


@pytest.mark.parametrize("kind", DISTRACTORS)
def test_distractors_render_with_their_sizes(kind):
    img, w_m, h_m = render_distractor(kind, 64, np.random.default_rng(3))
    (w0, w1), (h0, h1) = SIZES[kind]
    assert w0 <= w_m <= w1 and h0 <= h_m <= h1
    assert img.dtype == np.uint8 and img.shape[0] == 64 and img.shape[2] == 4
    assert img.shape[1] == round(64 * w_m / h_m)
    assert img[..., 3].mean() > 0.4 * 255
    again, w2, h2 = render_distractor(kind, 64, np.random.default_rng(3))
    assert np.array_equal(img, again) and (w2, h2) == (w_m, h_m)


def test_distractor_physical_sizes():
    rng = np.random.default_rng(0)
    assert render_distractor("licence_plate", 32, rng)[1:] == (0.305, 0.152)
    _, w, h = render_distractor("billboard", 32, rng)
    assert w >= 6.0 and h >= 3.0  # several metres
    with pytest.raises(ConfigError, match="expected one of"):
        render_distractor("hot_air_balloon", 32, rng)
