"""``signhunter draw``: one frame with its annotation, detection or track boxes, as an image."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, stderr_console
from signhunter.cli.options import required_argument
from signhunter.errors import ConfigError, InputError, unknown_name


def register(app: typer.Typer) -> None:
    app.command("draw")(draw_command)


def _table_kind(path: Path) -> str:
    import pyarrow.parquet as pq

    from signhunter.tables import SCHEMAS, read_metadata_from_schema

    try:
        schema = pq.read_schema(path)
    except Exception as err:  # noqa: BLE001 - pyarrow raises several kinds for a bad file
        raise InputError(
            f"not a readable Parquet file ({str(err).splitlines()[0]})", path
        ) from None
    kind = read_metadata_from_schema(schema).get("table")
    if kind in ("annotations", "detections", "tracks", "truth_annotations"):
        return kind
    if kind in SCHEMAS:
        raise InputError(f"a {kind!r} table has no boxes to draw", path)
    names = set(schema.names)
    return (
        "tracks"
        if "track_id" in names
        else "detections"
        if "detection_id" in names
        else "annotations"
    )


def _segment_folder(name: str, meta: dict, data: Path | None, table: Path) -> Path:
    from signhunter.io.segments import SegmentFolders

    folder = SegmentFolders(meta.get("segments"), data).get(name)
    if folder is not None and folder.is_dir():
        return folder
    if data is not None:
        raise InputError(f"--data: no folder of segment {name!r} under it", data)
    raise InputError(
        f"does not say where segment {name!r} is; give --data DIR (the folder holding it)", table
    )


@handle_errors
def draw_command(
    source: Path = required_argument(
        "A segment folder, or an annotations, detections or tracks table (Parquet)."
    ),
    frame: int = typer.Option(..., "--frame", help="Frame number (0-based)."),
    output: Path = typer.Option(..., "-o", "--output", help="Image to write (.png or .jpg)."),
    segment: str | None = typer.Option(
        None, "--segment", help="Which segment, when there are several."
    ),
    data: Path | None = typer.Option(
        None, "--data", help="Folder holding the segments of a table."
    ),
) -> None:
    """Draw frame K of a segment with its boxes and labels (scores for detections)."""
    import cv2

    from signhunter.draw import draw_boxes
    from signhunter.io.images import read_image
    from signhunter.io.segments import read_survey
    from signhunter.tables import atomic_write, read_table

    if not source.exists():
        raise InputError("no such file or folder", source)
    if source.is_dir():
        survey = read_survey([source])
        names = sorted(survey.roots)
        if not names:
            raise InputError("holds no segment (no Annotations/ or JPEGImages/)", source)
        if segment is None and len(names) > 1:
            raise ConfigError(
                f"{source} holds {len(names)} segments; choose one with --segment (e.g. {names[0]})"
            )
        name = segment or names[0]
        if name not in survey.roots:
            raise unknown_name("segment", name, names)
        boxes = survey.annotations[survey.annotations["segment"] == name]
        frames = survey.frames[survey.frames["segment"] == name]
        root = survey.roots[name]
    else:
        kind = _table_kind(source)
        table = read_table(source, kind)
        names = sorted(set(table["segment"]))
        if segment is None and len(names) > 1:
            raise ConfigError(
                f"{source} holds {len(names)} segments; choose one with --segment (e.g. {names[0]})"
            )
        if segment is not None and segment not in names:
            raise unknown_name("segment", segment, names)
        if not names:
            raise InputError("the table is empty: no segment to draw", source)
        name = segment or names[0]
        folder = _segment_folder(name, table.attrs.get("signhunter", {}), data, source)
        survey = read_survey([folder])
        frames = survey.frames
        root = next(iter(survey.roots.values()))
        boxes = table[table["segment"] == name]
    if not len(frames):
        raise InputError("segment has no readable frame", root)
    lo, hi = int(frames["frame"].min()), int(frames["frame"].max())
    row = frames[frames["frame"] == frame]
    if not len(row):
        raise ConfigError(f"frame {frame} is not in segment {name!r}: valid frames are {lo}-{hi}")
    image = read_image(Path(root) / row["image"].iloc[0])
    drawn = draw_boxes(image, boxes[boxes["frame"] == frame].to_dict("records"))
    ext = output.suffix.lower() or ".png"
    if ext not in (".png", ".jpg", ".jpeg"):
        raise ConfigError(f"output must be a .png or .jpg file, got {output.name!r}")
    ok, buf = cv2.imencode(ext, cv2.cvtColor(drawn, cv2.COLOR_RGB2BGR))
    atomic_write(output, lambda f: f.write(buf.tobytes()))
    n = int((boxes["frame"] == frame).sum())
    stderr_console().print(f"drew frame {frame} of {name} with {n} box(es) to {output}")
