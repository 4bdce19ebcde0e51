"""What a reader reports instead of raising: one :class:`Problem` per bad item.

A reader never stops at a bad frame: it records a Problem naming the file, skips that frame
(or object), and keeps every good one. ``kind`` is a short stable key for counting problems
(the ``inspect`` summary groups by it); ``skips`` says what was dropped because of it.
"""

from __future__ import annotations

from dataclasses import dataclass

# what a problem made the reader drop
SKIPS_NOTHING = ""
SKIPS_FRAME = "frame"
SKIPS_OBJECT = "object"


@dataclass(frozen=True)
class Problem:
    """One bad input item. ``str(problem)`` is the one-line "path: message" for the user."""

    path: str
    message: str
    kind: str = "other"
    skips: str = SKIPS_NOTHING

    def __str__(self) -> str:
        return f"{self.path}: {self.message}"


# The problem kinds readers emit (documented in docs/inputs.md).
KINDS = {
    "missing-image": "an annotation XML without its image",
    "missing-xml": "an image without its annotation XML (no camera pose)",
    "corrupt-image": "an image that cannot be opened or decoded, or is truncated",
    "bad-xml": "an annotation XML that does not parse",
    "missing-location": "an annotation XML without a usable <Location>",
    "bad-coordinate": "a NaN, non-numeric or out-of-range latitude, longitude or heading",
    "no-gps": "a photo without EXIF GPS position",
    "no-heading": "a frame whose heading was derived from the trajectory",
    "stationary": "a frame whose heading cannot be derived (no movement)",
    "magnetic-heading": "headings relative to magnetic north, used uncorrected",
    "size-mismatch": "an XML <size> that differs from the image",
    "bad-box": "an object box that is empty, non-numeric or outside the image",
    "box-clipped": "an object box partly outside the image, clipped to it",
    "bad-sign-position": "an object with a missing, NaN or out-of-range sign position",
    "bad-assembly": "an <assembly> value that is not a boolean",
    "missing-id": "an object without <id> (an id was derived)",
    "duplicate-id": "the same sign id twice in one image",
    "missing-label": "an object without <name>",
    "duplicate-stem": "two images with the same file stem",
    "duplicate-xml": "two different annotation files for one frame",
    "empty-segment": "a segment with no usable frame",
    "bad-row": "a frames-table row with a missing value, or a time that cannot be read",
    "cut-video": "a video cut off mid-file: its frames up to the cut were sampled",
}


def corrupt_frame(path, err) -> Problem:
    """The problem of a frame skipped for its image, which is missing, corrupt or (verified)
    does not decode: ``err``, the reader's InputError."""
    return Problem(str(path), f"{err.message}; frame skipped", "corrupt-image", SKIPS_FRAME)
