"""A synthetic segment as a video with a GPS track gives the signs of its JPEG folder.

    .venv/bin/python -m benchmarks.video_input SEGMENT OUT [--threads N]

``SEGMENT``: one segment folder of a synthetic world (its truth beside it). Its JPEGs become an
H.264 video at its own frame rate (1 fps; ``--crf``, 12 by default: a dashcam's high-quality
setting; ``--codec libx264rgb --crf 0`` lossless; ``--codec mpeg4`` for MPEG-4 part 2 at
quality scale 2) named after the segment, its
recorded camera poses a GPX track (GPX 1.0, with the course) one point a second from a fixed
UTC time that is also the video's ``creation_time``. Then ``signhunter run`` on the folder and
``signhunter run`` on the video (sampled back every second into its sidecar folder) write two
run folders, and this compares them: the frames' positions, the signs paired one-to-one
within 1 m, and the metrics of each against the segment's truth. Writes OUT/video_input.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

T0 = 1_700_000_000.0  # the video's creation time and the track's first point (UTC seconds)


def _iso(t: float) -> str:
    return datetime.fromtimestamp(t, timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def write_video_and_track(
    segment: Path, out: Path, codec: str = "libx264", crf: int = 12
) -> tuple[Path, Path]:
    """``(video, gpx)`` of ``segment``'s frames and camera poses, named after the segment."""
    import av

    from signhunter.io.images import read_image
    from signhunter.io.segments import read_survey

    survey = read_survey([segment])
    poses = survey.frames.sort_values("frame").reset_index(drop=True)
    root = survey.roots[poses["segment"][0]]
    video = out / f"{segment.name}.mp4"
    with av.open(str(video), "w", options={"movflags": "faststart"}) as c:
        c.metadata["creation_time"] = _iso(T0)
        stream = c.add_stream(codec, rate=1)
        first = read_image(root / poses["image"][0])
        pix = "rgb24" if codec == "libx264rgb" else "yuv420p"  # libx264rgb crf 0: lossless
        stream.width, stream.height, stream.pix_fmt = first.shape[1], first.shape[0], pix
        stream.options = {"qscale": "2"} if codec == "mpeg4" else {"crf": str(crf)}
        for image in poses["image"]:
            frame = av.VideoFrame.from_ndarray(
                np.ascontiguousarray(read_image(root / image)), "rgb24"
            )
            for packet in stream.encode(frame):
                c.mux(packet)
        for packet in stream.encode():
            c.mux(packet)
    points = "".join(
        f'<trkpt lat="{r.camera_lat!r}" lon="{r.camera_lon!r}"><time>{_iso(T0 + i)}</time>'
        f"<course>{float(r.camera_heading)!r}</course></trkpt>"
        for i, r in enumerate(poses.itertuples())
    )
    gpx = out / f"{segment.name}.gpx"
    gpx.write_text(
        '<?xml version="1.0"?><gpx version="1.0" creator="signhunter benchmark" '
        f'xmlns="http://www.topografix.com/GPX/1/0"><trk><trkseg>{points}</trkseg></trk></gpx>'
    )
    return video, gpx


def _run(args: list[str]) -> None:
    cmd = [sys.executable, "-m", "signhunter", *args]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stderr}")


def compare(jpeg_run: Path, video_run: Path) -> dict:
    """The two runs' signs paired one-to-one within 1 m (per segment, by distance)."""
    from signhunter.assignment import assign
    from signhunter.evaluate.matching import distance_matrix
    from signhunter.tables import read_table

    a = read_table(jpeg_run / "signs.parquet", "signs")
    b = read_table(video_run / "signs.parquet", "signs")
    dist = distance_matrix(a, b)
    rows, cols = assign(dist, cutoff=1.0)
    same_label = [a["label"].iloc[i] == b["label"].iloc[j] for i, j in zip(rows, cols, strict=True)]
    return {
        "signs_jpeg": len(a),
        "signs_video": len(b),
        "paired_within_1m": len(rows),
        "paired_same_label": int(sum(same_label)),
        "pair_distance_max_m": float(dist[rows, cols].max()) if len(rows) else None,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("segment", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--codec", default="libx264", choices=("libx264", "libx264rgb", "mpeg4"))
    ap.add_argument("--crf", type=int, default=12)
    ap.add_argument(
        "--frame-format",
        default="jpeg",
        choices=("jpeg", "png"),
        help="png: sampled with `signhunter frames --frame-format png` (the decoded pixels)",
    )
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    video, gpx = write_video_and_track(a.segment, a.out, a.codec, a.crf)
    threads = ["--threads", str(a.threads)]
    if not (a.out / "run-jpeg" / "signs.parquet").is_file():  # the folder's run, once
        _run(["run", str(a.segment), "-o", str(a.out / "run-jpeg"), *threads])
    if a.frame_format == "png":  # sampled into a frames folder named after the segment
        frames = a.out / "png" / a.segment.name
        _run(
            ["frames", str(video), "--track", str(gpx), "-o", str(frames), "--frame-format", "png"]
        )
        _run(["run", str(frames), "-o", str(a.out / "run-video"), *threads])
    else:
        _run(["run", str(video), "--track", str(gpx), "-o", str(a.out / "run-video"), *threads])
    for name in ("run-jpeg", "run-video"):
        truth = ["--truth", str(a.segment), "--radius", "15", "-o", str(a.out / f"eval-{name}")]
        _run(["evaluate", str(a.out / name / "signs.parquet"), *truth])
    keys = ("tp", "fp", "fn", "precision", "recall", "f1", "error_mean_m", "label_accuracy")
    metrics = {}
    for name in ("run-jpeg", "run-video"):
        m = json.loads((a.out / f"eval-{name}" / "metrics.json").read_text())
        metrics[name] = {k: m.get(k) for k in keys}
    report = {
        "segment": str(a.segment),
        "video": f"{a.codec} crf {a.crf}" if a.codec != "mpeg4" else "mpeg4 qscale 2",
        "frames": a.frame_format,
    }
    report["signs"] = compare(a.out / "run-jpeg", a.out / "run-video")
    report["metrics"] = metrics
    (a.out / "video_input.json").write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
