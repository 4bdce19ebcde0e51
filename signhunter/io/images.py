"""Reading images: the full decode (:func:`read_image`) and the header only (:func:`image_size`).

Both raise :class:`~signhunter.errors.InputError` naming the file for a missing, unreadable,
corrupt or truncated image, so a caller can record it and go on with the next frame.

Pixels are returned in the stored orientation (the EXIF Orientation tag is not applied), so
the array, :func:`image_size` and the boxes of an annotation all use the same pixel grid.

**A pixel cap** (:data:`MAX_PIXELS`, 100 megapixels: a 360-degree rig's 11.9K x 5.9K frame
fits): an image whose header claims more is refused from the header alone, before a byte of
it is decoded, as any other bad image (a decompression bomb claims 20000 x 20000 in a few
kilobytes; decoding 12000 x 12000 costs 7 GB).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from signhunter.errors import InputError

MAX_PIXELS = 100_000_000

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")
JPEG_SUFFIXES = (".jpg", ".jpeg")

_SOI = b"\xff\xd8"
_SOS = b"\xff\xda"
_EOI = b"\xff\xd9"


def is_image_name(name: str, suffixes: tuple[str, ...] = IMAGE_SUFFIXES) -> bool:
    return not name.startswith(".") and Path(name).suffix.lower() in suffixes


def _read_bytes(path: Path) -> bytes:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError("image not found", path) from None
    except IsADirectoryError:
        raise InputError("is a folder, expected an image", path) from None
    except OSError as err:
        raise InputError(f"cannot read image ({err.strerror or err})", path) from None
    if not data:
        raise InputError("image file is empty", path)
    return data


def jpeg_is_complete(data: bytes) -> bool:
    """Whether JPEG bytes end their last scan with an end-of-image marker.

    Entropy-coded data never holds the bytes FF D9 (a data FF is stuffed as FF 00), so the
    last start-of-scan being followed by an end-of-image means the file was not cut short.
    An embedded EXIF thumbnail has its own markers, but they all come before the main scan.
    """
    sos = data.rfind(_SOS)
    return sos >= 0 and data.find(_EOI, sos) >= 0


class PixelCapError(InputError):
    """An image refused for its size alone (a decompression bomb, or just too large)."""


def check_pixels(width: int, height: int, path, max_pixels: int = MAX_PIXELS) -> None:
    """InputError for an image over the pixel cap (or of no pixels)."""
    if width <= 0 or height <= 0:
        raise InputError(f"image header gives size {width}x{height}", path)
    if width * height > max_pixels:
        raise PixelCapError(
            f"image of {width}x{height} ({width * height / 1e6:.0f} MP) is over the "
            f"{max_pixels / 1e6:.0f} MP cap (a decompression bomb?); not decoded",
            path,
        )


def open_header(source, path):
    """``PIL.Image`` of ``source`` (a path or a file object) with only its header read:
    PIL's own decompression-bomb checks become the pixel cap's one-line InputError, and its
    size is checked against :data:`MAX_PIXELS`. Use as a context manager."""
    import warnings

    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(source)
    except Image.DecompressionBombError as err:
        raise PixelCapError(f"image over PIL's pixel limit, not decoded ({err})", path) from None
    except UnidentifiedImageError:
        raise InputError("not an image (unrecognised header)", path) from None
    except (OSError, ValueError, SyntaxError) as err:
        raise InputError(f"cannot read image header ({err})", path) from None
    try:
        check_pixels(*im.size, path)
    except InputError:
        im.close()
        raise
    return im


def read_image(path: str | Path) -> np.ndarray:
    """Decode an image file to an ``(H, W, 3)`` uint8 RGB array.

    Raises InputError for a missing, empty, corrupt or truncated file (a JPEG must end its
    scan with an end-of-image marker: a file cut short would otherwise decode as grey rows).
    """
    import io

    import cv2  # lazily: the CLI imports this module at start-up

    path = Path(path)
    data = _read_bytes(path)
    is_jpeg = data.startswith(_SOI)
    if is_jpeg and not jpeg_is_complete(data):
        raise InputError("truncated JPEG (no end-of-image marker after the last scan)", path)
    try:  # the pixel cap, from the header alone; a header PIL cannot read is cv2's to judge
        with open_header(io.BytesIO(data), path):
            pass
    except PixelCapError:
        raise
    except InputError:
        pass
    flags = cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION
    try:
        bgr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)
    except cv2.error as err:
        raise InputError(f"cannot decode image ({str(err).splitlines()[0]})", path) from None
    if bgr is None or bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.size == 0:
        kind = "JPEG" if is_jpeg else "image"
        raise InputError(f"corrupt {kind}: cannot be decoded", path)
    return np.ascontiguousarray(bgr[:, :, ::-1])


def checked_image(read, path: str | Path, verify: bool):
    """``read(path)`` (an image's size from its header, its EXIF), the image also decoded with
    ``verify`` (:func:`read_image`): an InputError for one that is missing or corrupt."""
    out = read(path)
    if verify:
        read_image(path)
    return out


def image_size(path: str | Path) -> tuple[int, int]:
    """``(width, height)`` of an image from its header only (no pixel decode)."""
    path = Path(path)
    if not path.exists():
        raise InputError("image not found", path)
    with open_header(path, path) as im:
        width, height = im.size
    return int(width), int(height)
