"""synth --backgrounds: signs drawn into real photographs with their look; the photograph's
own boxed signs become box-only annotations, never background."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from signhunter.synth.backgrounds import composite, cover, matte, noise_sigma, photo_look


def test_noise_estimate_recovers_the_sigma_of_white_noise():
    rng = np.random.default_rng(0)
    flat = np.full((400, 400), 120.0) + rng.normal(0, 5.0, (400, 400))
    assert noise_sigma(flat) == pytest.approx(5.0, rel=0.05)


def test_the_two_backdrop_matte_gives_exact_colour_and_alpha():
    colour = np.array([200.0, 40.0, 10.0])
    a = 0.25
    black = np.full((2, 2, 3), colour * a)
    white = np.full((2, 2, 3), colour * a + 255 * (1 - a))
    got, alpha = matte(black.astype(np.uint8), white.astype(np.uint8))
    assert alpha == pytest.approx(np.full((2, 2), a), abs=1 / 255)
    assert got[0, 0] == pytest.approx(colour, abs=255 / (255 * a))


def test_cover_scales_to_fill_the_frame_and_maps_boxes():
    img = np.zeros((100, 200, 3), np.uint8)
    boxes = np.array([[10, 10, 30, 30], [0, 0, 4, 100]], np.float32)
    out, b, keep = cover(img, boxes, 400, 200, np.random.default_rng(0))
    assert out.shape == (200, 400, 3)  # x 2 in both: no cut
    assert b[0].tolist() == [20, 20, 60, 60] and keep.tolist() == [True, True]


def test_a_dark_blurred_noisy_photograph_darkens_blurs_and_noises_the_drawing():
    rng = np.random.default_rng(1)
    dark = np.clip(40 + rng.normal(0, 6, (120, 160, 3)), 0, 255).astype(np.uint8)
    dark = cv2.GaussianBlur(dark, (0, 0), 2.0)
    dark = np.clip(dark + rng.normal(0, 4, dark.shape), 0, 255).astype(np.uint8)
    look = photo_look(dark)
    assert look.gain.mean() < 0.6 and look.blur_sigma > 0.8 and look.noise > 2.0
    colour = np.zeros((120, 160, 3), np.float32)
    colour[40:80, 60:100] = 230.0
    alpha = np.zeros((120, 160), np.float32)
    alpha[40:80, 60:100] = 1.0
    out = composite(dark, colour, alpha, np.random.default_rng(2)).astype(np.float32)
    inside = out[50:70, 70:90]
    assert inside.mean() < 230 * 0.6  # lit like the photograph
    assert inside.std() > 1.0  # its noise
    # outside the drawing the photograph stays (up to the JPEG re-encoding)
    assert np.abs(out[:20, :20] - dark[:20, :20]).mean() < 6


def _gtsdb(folder, rng):
    (folder / "images").mkdir(parents=True)
    for i in range(2):
        img = np.clip(110 + rng.normal(0, 8, (540, 960, 3)), 0, 255).astype(np.uint8)
        cv2.imwrite(str(folder / "images" / f"0000{i}.jpg"), img)
    (folder / "gt.txt").write_text("00000.ppm;100;100;139;139;14\n00001.ppm;800;50;829;79;13\n")


@pytest.mark.slow
def test_a_backdrop_world_keeps_the_photographs_boxes_without_positions(tmp_path):
    from signhunter.io.segments import read_survey
    from signhunter.synth.config import SynthConfig
    from signhunter.synth.generate import generate

    _gtsdb(tmp_path / "photos", np.random.default_rng(3))
    cfg = SynthConfig(
        segments=1, frames=12, seed=11, width=960, height=540, backgrounds=str(tmp_path / "photos")
    )
    generate(cfg, tmp_path / "w")
    s = read_survey([tmp_path / "w"])
    assert s.problems == []
    own = s.annotations[s.annotations["label"].str.startswith("gtsdb-")]
    drawn = s.annotations[~s.annotations["label"].str.startswith("gtsdb-")]
    assert len(own) and own[["lat", "lon"]].isna().all().all()
    assert len(drawn) and drawn[["lat", "lon"]].notna().all().all()
    # the photographs are 960 x 540 like the frames: their boxes stand where gt.txt says
    edges = own[["x1", "y1", "x2", "y2"]].drop_duplicates().to_numpy().tolist()
    assert all(b in ([100, 100, 140, 140], [800, 50, 830, 80]) for b in edges)
    # same config, same bytes
    generate(cfg, tmp_path / "w2")
    a = (tmp_path / "w" / "seg_000" / "JPEGImages" / "000005.jpg").read_bytes()
    assert a == (tmp_path / "w2" / "seg_000" / "JPEGImages" / "000005.jpg").read_bytes()


def test_a_bad_backgrounds_folder_is_one_line(tmp_path):
    from typer.testing import CliRunner

    from signhunter.cli.app import build_app

    (tmp_path / "empty").mkdir()
    res = CliRunner().invoke(
        build_app(), ["synth", str(tmp_path / "w"), "--backgrounds", str(tmp_path / "empty")]
    )
    assert res.exit_code == 1 and "no photographs found" in res.output
