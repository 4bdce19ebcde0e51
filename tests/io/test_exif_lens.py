"""The lens tags of a photo's EXIF (read_exif_lens), which the survey camera is made from."""

from __future__ import annotations

import pytest
from PIL import Image
from PIL.TiffImagePlugin import IFDRational

from signhunter.errors import InputError
from signhunter.io.exif import (
    EXIF_IFD,
    FOCAL_LENGTH,
    FOCAL_LENGTH_35MM,
    FOCAL_PLANE_RESOLUTION_UNIT,
    FOCAL_PLANE_X_RESOLUTION,
    PIXEL_X_DIMENSION,
    read_exif_lens,
)


def _photo(path, tags, size=(320, 240)):
    exif = Image.Exif()
    ifd = exif.get_ifd(EXIF_IFD)
    ifd.update(tags)
    Image.new("RGB", size).save(path, exif=exif)
    return path


def test_focal_length_and_focal_plane_resolution_in_centimetres(tmp_path):
    p = _photo(
        tmp_path / "a.jpg",
        {
            FOCAL_LENGTH: IFDRational(43, 10),
            FOCAL_PLANE_X_RESOLUTION: IFDRational(8000, 1),  # px per cm
            FOCAL_PLANE_RESOLUTION_UNIT: 3,
            PIXEL_X_DIMENSION: 3200,
        },
    )
    lens = read_exif_lens(p)
    assert (lens.width, lens.height) == (320, 240)
    assert lens.focal_mm == pytest.approx(4.3) and lens.focal_35mm is None
    assert lens.plane_px_per_mm == pytest.approx(800.0) and lens.plane_width_px == 3200


def test_35mm_equivalent_and_missing_or_zero_tags(tmp_path):
    lens = read_exif_lens(_photo(tmp_path / "b.jpg", {FOCAL_LENGTH_35MM: 28}))
    assert lens.focal_35mm == 28.0 and lens.focal_mm is None
    zero = read_exif_lens(_photo(tmp_path / "c.jpg", {FOCAL_LENGTH_35MM: 0}))
    assert zero.focal_35mm is None  # 0 is "unknown" in EXIF
    plain = tmp_path / "d.jpg"
    Image.new("RGB", (8, 8)).save(plain)
    assert read_exif_lens(plain).focal_35mm is None
    with pytest.raises(InputError, match="image not found"):
        read_exif_lens(tmp_path / "missing.jpg")


def test_real_phone_photos_give_their_35mm_focal_length(lund):
    from signhunter.detect.camera import from_exif

    lens = read_exif_lens(lund / "01.jpg")
    assert lens.focal_35mm == 35.0 and lens.width == 1024
    cam = from_exif(lund / "01.jpg")
    assert cam.fx == pytest.approx(35.0 * 1024 / 36) and cam.source == "exif"
