"""Where the tracker's crops come from: segment folders named by the detections' metadata."""

from __future__ import annotations

from pathlib import Path


def image_loader(roots: dict[str, Path], data: Path | None):
    """``(load_image(segment, image), whether any folder is known)`` over segment folders:
    ``roots`` (a table's ``segments`` metadata), overridden by ``data``
    (:class:`~signhunter.io.segments.SegmentFolders`)."""
    from signhunter.errors import InputError
    from signhunter.io.images import read_image
    from signhunter.io.segments import SegmentFolders

    if data is not None and not Path(data).is_dir():
        raise InputError("--data: no such folder", data)
    folders = SegmentFolders(roots, data)

    def load(segment: str, image: str):
        root = folders.get(segment)
        if root is None:
            raise InputError(f"no folder known for segment {segment!r}", image)
        return read_image(root / image)

    return load, bool(folders)


def with_image_sizes(df, roots: dict, data: Path | None):
    """``df`` with ``width``/``height`` columns read from each frame's image header, so that
    the network's box features are relative to the real image size (detections tables need
    not carry it); an image whose header cannot be read keeps the 1920x1080 default (0). The
    folders are found as :func:`image_loader` finds them."""
    from signhunter.errors import InputError
    from signhunter.io.images import image_size
    from signhunter.io.segments import SegmentFolders

    folders = SegmentFolders(roots, data)
    sizes = {}
    for segment, image in df[["segment", "image"]].drop_duplicates().itertuples(index=False):
        root = folders.get(segment)
        try:
            sizes[(segment, image)] = image_size(root / image) if root is not None else (0, 0)
        except InputError:
            sizes[(segment, image)] = (0, 0)
    wh = [sizes[k] for k in zip(df["segment"], df["image"], strict=True)]
    df = df.copy()
    df["width"] = [w for w, _ in wh]
    df["height"] = [h for _, h in wh]
    return df
