"""``signhunter frames``, and a video or a frames table given to inspect and detect."""

from __future__ import annotations

import pandas as pd
import pytest
import video_inputs as vi
from typer.testing import CliRunner

from signhunter.cli.app import build_app

runner = CliRunner()


def _invoke(*args):
    return runner.invoke(build_app(), [str(a) for a in args])


@pytest.fixture
def drive(tmp_path):
    video = vi.write_mp4(tmp_path / "drive.mp4")
    track = vi.write_gpx(tmp_path / "drive.gpx", vi.north_track(n=6, speed=10.0))
    return video, track


def test_frames_writes_a_frames_table_segment(drive, tmp_path):
    video, track = drive
    out = tmp_path / "drive_frames"
    result = _invoke("frames", video, "--track", track, "-o", out)
    assert result.exit_code == 0, result.output
    assert "40 frames decoded, 4 sampled (every 1 s), 4 kept" in result.output
    assert "0 no GPS fix at that time, 0 stationary, 0 corrupt packets" in result.output
    table = pd.read_parquet(out / "frames.parquet")
    assert list(table.columns) == [
        "image",
        "lat",
        "lon",
        "heading",
        "time",
        "video",
        "video_time_s",
    ]
    assert all((out / image).is_file() for image in table["image"])
    assert vi.read_counter(out / table["image"][2]) == 20
    result = _invoke("inspect", out)
    assert result.exit_code == 0, result.output
    assert "frames 1" in result.output and "problems         none" in result.output


def test_png_frames_keep_the_decoded_pixels_exactly(drive, tmp_path):
    import av
    import numpy as np

    from signhunter.io.images import read_image

    video, track = drive
    out = tmp_path / "png"
    result = _invoke("frames", video, "--track", track, "-o", out, "--frame-format", "png")
    assert result.exit_code == 0, result.output
    table = pd.read_parquet(out / "frames.parquet")
    assert all(name.endswith(".png") for name in table["image"])
    with av.open(str(video)) as c:  # frame 20 of the video, decoded here
        decoded = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)][20]
    assert np.array_equal(read_image(out / table["image"][2]), decoded)
    bad = _invoke("frames", video, "--track", track, "-o", tmp_path / "x", "--frame-format", "gif")
    assert bad.exit_code == 2 and "expected one of jpeg, png" in bad.output


def test_frames_finds_the_track_beside_the_video_and_writes_the_sidecar(drive):
    video, _ = drive
    result = _invoke("frames", video, "--every-m", "15.5")
    assert result.exit_code == 0, result.output
    assert "3 kept" in result.output and "every 15.5 m" in result.output
    assert (video.parent / "drive.frames" / "frames.parquet").is_file()


def test_a_track_that_does_not_overlap_is_one_line_and_exit_1(drive, tmp_path):
    video, _ = drive
    old = vi.write_gpx(tmp_path / "old.gpx", vi.north_track(t0=vi.T0 - 7200))
    result = _invoke("frames", video, "--track", old, "-o", tmp_path / "out")
    assert result.exit_code == 1
    lines = [ln for ln in result.output.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and f"{video}: the GPS track {old}" in lines[0]
    assert "does not overlap" in lines[0]
    # a time offset puts the camera clock right
    result = _invoke("frames", video, "--track", old, "-o", tmp_path / "o2", "--time-offset", -7200)
    assert result.exit_code == 0, result.output
    assert "4 kept" in result.output


def test_a_cut_video_keeps_its_frames_and_exits_1(drive, tmp_path):
    video, track = drive
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(video.read_bytes()[: video.stat().st_size * 6 // 10])
    out = tmp_path / "out"
    result = _invoke("frames", cut, "--track", track, "-o", out)
    assert result.exit_code == 1
    assert f"error: {cut}: video cut off at" in result.output
    kept = pd.read_parquet(out / "frames.parquet")
    assert len(kept) >= 1 and all((out / i).is_file() for i in kept["image"])
    inspect = _invoke("inspect", out, "--strict")  # the cut stays a problem of the segment
    assert inspect.exit_code == 1 and "cut-video 1" in inspect.output


def test_bad_nmea_checksums_are_counted_not_fatal(drive, tmp_path):
    video, _ = drive
    lines = [vi.rmc(vi.T0 + i, vi.north_lat(10.0 * i), vi.LON0) for i in range(6)]
    lines[5] = lines[5][:-2] + ("00" if lines[5][-2:] != "00" else "11")
    nmea = tmp_path / "t.nmea"
    nmea.write_text("\n".join(lines))
    result = _invoke("frames", video, "--track", nmea, "-o", tmp_path / "out")
    assert result.exit_code == 0, result.output
    assert "4 kept" in result.output and "skipped 1 bad checksum" in result.output


def test_bad_options_are_refused(drive, tmp_path):
    video, track = drive
    result = _invoke("frames", video, "--every-s", "2", "--every-m", "5")
    assert result.exit_code == 2 and "--every-s or --every-m, not both" in result.output
    result = _invoke("frames", video, "--track", tmp_path / "nope.gpx")
    assert result.exit_code == 1 and "no such GPS track file" in result.output
    result = _invoke("inspect", tmp_path / "drive.gpx", "--track", track)
    assert result.exit_code == 2 and "--track given, but no video" in result.output
    result = _invoke("frames", tmp_path / "missing.mp4", "--track", track)
    assert result.exit_code == 1 and "missing.mp4: no such video file" in result.output


def test_inspect_a_video_samples_it_once_then_reuses_it(drive):
    video, _ = drive
    first = _invoke("inspect", video)
    assert first.exit_code == 0, first.output
    assert "4 kept -> " in first.output and "frames           4" in first.output
    again = _invoke("inspect", video)
    assert again.exit_code == 0 and "4 frames reused from" in again.output


@pytest.mark.slow
def test_detect_on_a_video_and_on_a_frames_table(drive, tmp_path):
    """The shipped detector, end to end, on tiny frames; the detections name the folder the
    images are relative to, and the tracker's image loader finds them there."""
    from signhunter.tables import read_table
    from signhunter.track.images import image_loader

    video, track = drive
    out = tmp_path / "d.parquet"
    result = _invoke("detect", video, "-o", out, "--workers", 0, "--threads", 1, "--every-s", 2)
    assert result.exit_code == 0, result.output
    assert "2 frames," in result.output and "0 skipped images" in result.output
    meta = read_table(out, "detections").attrs["signhunter"]
    folder = video.parent / "drive.frames"
    assert meta["segments"] == {"drive": str(folder.resolve())}
    load, known = image_loader(meta["segments"], None)
    assert known and load("drive", "images/000020.jpg").shape == (vi.H, vi.W, 3)
    # a frames table given as a file: its images relative to its folder
    table = tmp_path / "list.csv"
    table.write_text(
        "image,lat,lon,heading\n"
        f"{folder / 'images' / '000000.jpg'},44.0,-73.0,0\n"
        f"drive.frames/images/000020.jpg,44.0002,-73.0,0\n"
    )
    out2 = tmp_path / "d2.parquet"
    result = _invoke("detect", table, "-o", out2, "--workers", 0, "--threads", 1)
    assert result.exit_code == 0, result.output
    assert "2 frames," in result.output
    meta = read_table(out2, "detections").attrs["signhunter"]
    assert meta["segments"] == {"list": str(tmp_path.resolve())}
