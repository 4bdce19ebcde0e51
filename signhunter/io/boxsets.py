"""What the box-only readers (GTSDB, COCO, YOLO, Pascal VOC) share: rows, box checks, images.

A box-only set is photographs with boxed signs and no GPS: its frames have null camera
positions and headings (``heading_source`` ``none``), its annotations null sign positions.
Such frames train the detector's box and class terms (the GPS term is masked) and score
``evaluate-detector``; ``detect --boxes-only`` runs on them.

Every reader turns its format's box convention into the project's one: 0-based pixel edges,
origin top-left, ``x2``/``y2`` the exclusive right/bottom edges (docs/formats.md). A box outside
its image is left out (``bad-box``), one reaching outside is clipped (``box-clipped``); both are
counted problems that name the file. ``ignore`` marks a box that is neither a sign to learn nor
background (COCO ``iscrowd``, VOC ``difficult``, the unboxed signs mined by ``train detector
--unboxed``): training ignores the anchors on it.
"""

from __future__ import annotations

from pathlib import Path

from signhunter.errors import InputError
from signhunter.io.images import image_size, read_image
from signhunter.io.problems import SKIPS_FRAME, SKIPS_NOTHING, SKIPS_OBJECT, Problem
from signhunter.io.rows import annotations_frame, frames_frame

NO_HEADING = "none"  # heading_source of a frame without a camera pose


def ignored(annotations):
    """Which rows of an annotations table are ignore boxes (the ``ignore`` column; null or
    absent reads as false)."""
    import numpy as np

    if "ignore" not in annotations:
        return np.zeros(len(annotations), bool)
    return annotations["ignore"].fillna(False).astype(bool).to_numpy()


def frame_row(segment: str, image: str, frame: int, width: int, height: int) -> dict:
    """A frames row without a camera pose."""
    return {
        "segment": segment,
        "image": image,
        "frame": frame,
        "camera_lat": None,
        "camera_lon": None,
        "camera_heading": None,
        "width": width,
        "height": height,
        "heading_source": NO_HEADING,
    }


def annotation_row(frame: dict, k: int, label: str, box, ignore: bool = False) -> dict:
    """An annotations row of ``frame`` without a sign position; ``sign_id`` is image#k."""
    x1, y1, x2, y2 = box
    return {
        **{c: frame[c] for c in ("segment", "image", "frame", "width", "height")},
        **{c: None for c in ("camera_lat", "camera_lon", "camera_heading")},
        "sign_id": f"{frame['image']}#{k}",
        "label": label,
        "x1": x1,
        "y1": y1,
        "x2": x2,
        "y2": y2,
        "lat": None,
        "lon": None,
        "side": "",
        "assembly": False,
        "side_raw": "",
        "ignore": bool(ignore),
    }


def checked_box(
    box, size: tuple[int, int], path: str, what: str, problems: list[Problem]
) -> tuple[float, float, float, float] | None:
    """``box`` (x1, y1, x2, y2 edges) kept, clipped to the image, or None (a problem recorded)."""
    x1, y1, x2, y2 = (float(v) for v in box)
    w, h = size
    if not all(v == v and abs(v) != float("inf") for v in (x1, y1, x2, y2)):
        problems.append(
            Problem(path, f"{what}: box {box} is not numeric; left out", "bad-box", SKIPS_OBJECT)
        )
        return None
    if x2 <= x1 or y2 <= y1:
        problems.append(
            Problem(
                path, f"{what}: empty box {_fmt(x1, y1, x2, y2)}; left out", "bad-box", SKIPS_OBJECT
            )
        )
        return None
    if x1 >= w or y1 >= h or x2 <= 0 or y2 <= 0:
        problems.append(
            Problem(
                path,
                f"{what}: box {_fmt(x1, y1, x2, y2)} lies outside the {w}x{h} image; left out",
                "bad-box",
                SKIPS_OBJECT,
            )
        )
        return None
    if x1 < 0 or y1 < 0 or x2 > w or y2 > h:
        problems.append(
            Problem(
                path,
                f"{what}: box {_fmt(x1, y1, x2, y2)} reaches outside the {w}x{h} "
                "image; clipped to it",
                "box-clipped",
                SKIPS_NOTHING,
            )
        )
        x1, y1, x2, y2 = max(x1, 0.0), max(y1, 0.0), min(x2, float(w)), min(y2, float(h))
    return x1, y1, x2, y2


def _fmt(*values: float) -> str:
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"


def image_or_problem(path: Path, problems: list[Problem]) -> tuple[int, int] | None:
    """The image's (width, height) from its header, or None with a problem that skips it."""
    try:
        return image_size(path)
    except InputError as err:
        kind = "missing-image" if not path.exists() else "corrupt-image"
        problems.append(Problem(str(path), err.message, kind, SKIPS_FRAME))
        return None


def bad_file(path: Path | str, message: str, kind: str = "bad-labels") -> Problem:
    """A problem that drops a whole annotation file (its frame is skipped)."""
    return Problem(str(path), message, kind, SKIPS_FRAME)


def finish(frames: list[dict], anns: list[dict], folder: Path, problems, verify_images: bool):
    """The reader's ``(frames, annotations, problems)``; with ``verify_images`` every image is
    decoded and a corrupt one skipped with its boxes (a problem naming it)."""
    if verify_images:
        good = []
        for row in frames:
            try:
                read_image(Path(folder) / row["image"])
                good.append(row)
            except InputError as err:
                problems.append(
                    Problem(
                        str(Path(folder) / row["image"]), err.message, "corrupt-image", SKIPS_FRAME
                    )
                )
        keep = {r["image"] for r in good}
        frames, anns = good, [a for a in anns if a["image"] in keep]
    return frames_frame(frames), annotations_frame(anns), problems
