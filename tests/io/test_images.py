from __future__ import annotations

import numpy as np
import pytest

from signhunter.errors import InputError
from signhunter.io.images import image_size, jpeg_is_complete, read_image


def test_read_image_is_rgb_uint8(tmp_path, mk):
    p = tmp_path / "red.jpg"
    p.write_bytes(mk.jpeg_bytes(40, 30, colour=(220, 20, 10)))
    img = read_image(p)
    assert img.shape == (30, 40, 3) and img.dtype == np.uint8
    r, g, b = img.reshape(-1, 3).mean(axis=0)
    assert r > 180 and g < 60 and b < 60  # red first: RGB, not OpenCV's BGR
    assert image_size(p) == (40, 30)


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (None, "not found"),
        (b"", "empty"),
        (b"\xff\xd8\xff\xe0 junk junk", "truncated"),
        (b"GIF89a-nonsense", "corrupt"),
    ],
)
def test_read_image_errors_name_the_file(tmp_path, content, words):
    p = tmp_path / "x.jpg"
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(InputError) as exc:
        read_image(p)
    assert str(p) in str(exc.value) and words in str(exc.value)
    assert "\n" not in str(exc.value)


def test_truncated_jpeg_is_refused(tmp_path, mk):
    data = mk.jpeg_bytes(200, 100)
    assert jpeg_is_complete(data)
    for cut in (len(data) - 2, data.rfind(b"\xff\xda") + 40):
        p = tmp_path / f"t{cut}.jpg"
        p.write_bytes(data[:cut])
        assert not jpeg_is_complete(data[:cut])
        with pytest.raises(InputError, match="truncated"):
            read_image(p)


def test_image_size_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        image_size(tmp_path / "none.jpg")
    (tmp_path / "bad.jpg").write_bytes(b"hello")
    with pytest.raises(InputError, match="not an image"):
        image_size(tmp_path / "bad.jpg")


@pytest.mark.parametrize("side", [12000, 20000])
def test_a_decompression_bomb_is_refused_from_its_header(tmp_path, side):
    """A JPEG whose header claims side x side pixels in a few kilobytes: the 12000 one was
    decoded (7 GB), the 20000 one raised PIL's DecompressionBombError through inspect and
    detect. Both are one InputError from the header alone, for each way in."""
    from signhunter.io.exif import read_exif_info as read_exif
    from signhunter.io.images import PixelCapError

    path = tmp_path / "bomb.jpg"
    path.write_bytes(_jpeg_claiming(side, side))
    for read in (image_size, read_image, read_exif):
        with pytest.raises(PixelCapError, match=rf"{side}x{side}|pixel limit"):
            read(path)


def _jpeg_claiming(width: int, height: int) -> bytes:
    """A tiny real JPEG whose SOF0 frame header is rewritten to claim ``width x height``."""
    import cv2

    ok, buf = cv2.imencode(".jpg", np.zeros((8, 8, 3), np.uint8))
    data = bytearray(buf.tobytes())
    sof = data.find(b"\xff\xc0")
    data[sof + 5 : sof + 7] = height.to_bytes(2, "big")
    data[sof + 7 : sof + 9] = width.to_bytes(2, "big")
    return bytes(data)
