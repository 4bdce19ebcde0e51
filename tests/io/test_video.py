"""Sampling a video on its GPS track: every-s, every-m, time offset, stationary stretches, cut
files, non-overlapping tracks, and the frames folder's reuse."""

from __future__ import annotations

import json
import os

import pandas as pd
import pytest
import video_inputs as vi

from signhunter.errors import ConfigError, InputError, OutputError
from signhunter.io.gps_tracks import read_track
from signhunter.io.segments import read_survey
from signhunter.io.video import Sampling, sample_video
from signhunter.io.video_sidecar import sample_to_folder, video_frames


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """40 frames at 10 fps (4 s) and a track north at 10 m/s over 0..5 s."""
    root = tmp_path_factory.mktemp("drive")
    video = vi.write_mp4(root / "drive.mp4")
    track = vi.write_gpx(root / "drive.gpx", vi.north_track(n=6, speed=10.0))
    return video, track


def _sample(video, track, out, **kw):
    result = sample_video(video, read_track(track), out, Sampling(**kw))
    return result, pd.DataFrame(result.rows)


def _counters(out, rows):
    return [vi.read_counter(out / image) for image in rows["image"]]


def test_every_second_takes_one_frame_a_second_placed_by_time(drive, tmp_path):
    video, track = drive
    result, rows = _sample(video, track, tmp_path)
    assert (result.decoded, result.sampled, result.written) == (40, 4, 4)
    assert (result.no_fix, result.stationary, result.corrupt_packets, result.cut) == (0, 0, 0, None)
    assert _counters(tmp_path, rows) == [0, 10, 20, 30]
    assert list(rows["image"]) == [f"images/{k:06d}.jpg" for k in (0, 10, 20, 30)]
    assert list(rows["video_time_s"]) == pytest.approx([0.0, 1.0, 2.0, 3.0])
    assert list(rows["time"]) == pytest.approx([vi.T0 + t for t in range(4)])
    # the frame at t = 2 s is 20 m north
    assert rows["lat"].tolist() == pytest.approx([vi.north_lat(10.0 * t) for t in range(4)])
    assert (rows["lon"] == vi.LON0).all()
    assert ((rows["heading"] % 360).abs() < 1e-6).all()  # north: the bearing of travel
    assert result.alignment == "the video's creation_time"


def test_every_half_second(drive, tmp_path):
    video, track = drive
    result, rows = _sample(video, track, tmp_path, every_s=0.5)
    assert _counters(tmp_path, rows) == list(range(0, 40, 5)) and result.sampled == 8
    # t = 2.5 s: 25 m north
    assert rows["lat"][5] == pytest.approx(vi.north_lat(25.0), abs=1e-12)


def test_every_metres_of_travel(drive, tmp_path):
    video, track = drive
    # 10 m/s at 10 fps: 1 m a frame, so a frame once 15.5 m are travelled: 0, 16, 32
    result, rows = _sample(video, track, tmp_path, every_m=15.5)
    assert _counters(tmp_path, rows) == [0, 16, 32] and result.written == 3
    assert rows["lat"].tolist() == pytest.approx([vi.north_lat(m) for m in (0.0, 16.0, 32.0)])


def test_time_offset_shifts_the_camera_clock(drive, tmp_path):
    video, track = drive
    result, rows = _sample(video, track, tmp_path, time_offset_s=2.0)
    # video second t is track second t + 2: 10 (t + 2) m north; t = 3 is the track's last point
    assert rows["lat"].tolist() == pytest.approx([vi.north_lat(10.0 * (t + 2)) for t in range(4)])
    result, rows = _sample(video, track, tmp_path / "b", time_offset_s=3.5)
    # t = 2 and 3 are 5.5 and 6.5 s on the track, past its end at 5 s
    assert (result.sampled, result.written, result.no_fix) == (4, 2, 2)


def test_a_stationary_stretch_gives_one_frame(tmp_path):
    video = vi.write_mp4(tmp_path / "v.mp4", n_frames=50)
    metres = [0, 10, 10, 10, 20, 30]  # stopped from 1 s to 3 s
    pts = [(vi.T0 + i, vi.north_lat(m), vi.LON0) for i, m in enumerate(metres)]
    result, rows = _sample(video, vi.write_gpx(tmp_path / "v.gpx", pts), tmp_path)
    assert (result.sampled, result.written, result.stationary) == (5, 3, 2)
    assert _counters(tmp_path, rows) == [0, 10, 40]
    assert ((rows["heading"] % 360).abs() < 1e-6).all()  # the stop keeps the bearing of travel


def test_a_track_on_the_video_clock_and_a_video_without_creation_time(tmp_path):
    video = vi.write_mp4(tmp_path / "v.mp4", n_frames=20, creation=None)
    csv = tmp_path / "v.csv"
    csv.write_text(
        "time,lat,lon\n" + "".join(f"{t},{vi.north_lat(5 * t)!r},{vi.LON0}\n" for t in range(3))
    )
    result, rows = _sample(video, csv, tmp_path)
    assert result.alignment == "the track's seconds are the video's"
    assert rows["lat"].tolist() == pytest.approx([vi.north_lat(0), vi.north_lat(5.0)])
    gpx = vi.write_gpx(tmp_path / "g.gpx", vi.north_track(n=3, t0=vi.T0 + 3600))
    result, rows = _sample(video, gpx, tmp_path / "g")
    assert result.alignment.startswith("the video has no creation_time")
    assert rows["time"].tolist() == pytest.approx([vi.T0 + 3600, vi.T0 + 3601])


def test_a_track_that_does_not_overlap_is_one_line(drive, tmp_path):
    video, _ = drive
    track = vi.write_gpx(tmp_path / "old.gpx", vi.north_track(t0=vi.T0 - 86400))
    with pytest.raises(InputError) as err:
        _sample(video, track, tmp_path / "out")
    text = str(err.value)
    assert text.startswith(f"{video}: the GPS track {track}") and "does not overlap" in text
    assert "--time-offset" in text and "\n" not in text
    assert not (tmp_path / "out").exists()  # nothing written


def _packet_span(video, index):
    import av

    with av.open(str(video)) as c:
        packets = [p for p in c.demux(c.streams.video[0]) if p.size]
        return packets[index].pos, packets[index].size


def test_a_video_cut_mid_file_keeps_the_frames_before_the_cut(drive, tmp_path):
    video, track = drive
    pos, size = _packet_span(video, 15)
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(video.read_bytes()[: pos + size // 2])  # half of packet 15 is there
    result, rows = _sample(cut, track, tmp_path)
    assert (result.decoded, result.corrupt_packets, result.written) == (15, 1, 2)
    assert _counters(tmp_path, rows) == [0, 10]
    assert result.cut.startswith("video cut off at 1.4 s of 4.0 s")
    assert "15 frames decoded of 40" in result.cut


def test_a_video_cut_before_its_index_or_not_a_video_is_one_line(tmp_path, drive):
    _, track = drive
    video = vi.write_mp4(tmp_path / "v.mp4", faststart=False)  # the index (moov) at the end
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(video.read_bytes()[: video.stat().st_size // 2])
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video" * 20)
    for bad in (cut, junk):
        with pytest.raises(InputError, match="cannot open the video") as err:
            _sample(bad, track, tmp_path / "out")
        assert str(err.value).startswith(str(bad)) and "\n" not in str(err.value)


def test_sampling_options_are_checked():
    for kw in ({"every_s": 0}, {"every_m": -1.0}, {"time_offset_s": float("nan")}):
        with pytest.raises(ConfigError, match="expected"):
            Sampling(**kw)


def test_the_frames_folder_is_a_segment_and_is_reused_until_something_changes(drive, tmp_path):
    video, track = drive
    folder = tmp_path / "drive.frames"
    got, first = video_frames(video, track, folder, Sampling(every_s=0.5))
    assert got == folder and not first.reused and first.written == 8
    survey = read_survey([folder])
    assert [s.kind for s in survey.segments] == ["frames"] and list(survey.roots) == ["drive"]
    assert survey.problems == [] and len(survey.frames) == 8
    assert (survey.frames["width"] == vi.W).all()
    again = video_frames(video, track, folder, Sampling(every_s=0.5))[1]
    assert again.reused and again.written == 8 and again.decoded == 40
    other = video_frames(video, track, folder, Sampling(every_s=1.0))[1]
    assert not other.reused and other.written == 4
    assert len(list((folder / "images").iterdir())) == 4  # the earlier frames are gone
    sig = json.loads((folder / "signature.json").read_text())
    assert sig["sampling"]["every_s"] == 1.0 and sig["video"]["size"] == video.stat().st_size
    os.utime(track, ns=(1, 1))  # the track changed
    assert not video_frames(video, track, folder, Sampling(every_s=1.0))[1].reused


def test_a_folder_of_other_files_is_not_overwritten(drive, tmp_path):
    video, track = drive
    (tmp_path / "mine.txt").write_text("keep me")
    with pytest.raises(OutputError, match="holds other files"):
        sample_to_folder(video, track, tmp_path, Sampling())
    assert (tmp_path / "mine.txt").read_text() == "keep me"


def test_a_synthetic_segment_as_video_and_gpx_samples_back_to_its_poses(tmp_path):
    """A synth segment's JPEGs as a 1 fps MP4 and its camera poses as a GPX (times 1 s apart):
    sampled every second, each frame is back at its pose (0.5 m, 1 degree)."""
    from signhunter.geo import angle_diff_deg, haversine_m
    from signhunter.io.images import read_image
    from signhunter.io.trajectory import headings_from_track
    from signhunter.synth.config import SynthConfig
    from signhunter.synth.generate import generate

    world = tmp_path / "world"
    generate(SynthConfig(segments=1, frames=6, seed=5, width=160, height=96), world)
    seg = read_survey([world])
    poses = seg.frames.sort_values("frame").reset_index(drop=True)
    root = seg.roots[poses["segment"][0]]
    images = [read_image(root / image) for image in poses["image"]]
    video = vi.write_mp4(tmp_path / "seg.mp4", fps=1, images=images)
    for with_course in (True, False):
        pts = [
            (
                vi.T0 + i,
                r.camera_lat,
                r.camera_lon,
                float(r.camera_heading) if with_course else None,
            )
            for i, r in enumerate(poses.itertuples())
        ]
        track = vi.write_gpx(tmp_path / "seg.gpx", pts, version="1.0")
        out = tmp_path / f"out{with_course}"
        _, rows = _sample(video, track, out)
        assert len(rows) == len(poses)
        dist = haversine_m(rows["lat"], rows["lon"], poses["camera_lat"], poses["camera_lon"])
        assert float(dist.max()) < 0.5
        # without a course: the bearing of travel, which the synthetic camera's own heading
        # (a compass bias and jitter) is not, so that one is checked on the poses' trajectory
        expected = (
            poses["camera_heading"]
            if with_course
            else headings_from_track(poses["camera_lat"], poses["camera_lon"])
        )
        assert float(abs(angle_diff_deg(rows["heading"], expected)).max()) < 1.0


def test_an_interrupted_sampling_is_sampled_again_into_its_own_folder(drive, tmp_path):
    """Killed after some images (no signature, no table yet): the same command samples the
    folder again instead of refusing it; a folder with anything else is still refused."""
    video, track = drive
    folder = tmp_path / "drive.frames"
    (folder / "images").mkdir(parents=True)
    (folder / "images" / "000000.jpg").write_bytes(b"half a frame")
    (folder / "images" / ".000010.jpg.abc.tmp").write_bytes(b"")  # an atomic write cut short
    result = sample_to_folder(video, track, folder, Sampling())
    assert result.written == 4 and (folder / "frames.parquet").is_file()
    assert sorted(p.name for p in (folder / "images").iterdir() if p.suffix == ".jpg") == [
        f"{k:06d}.jpg" for k in (0, 10, 20, 30)
    ]
    other = tmp_path / "other.frames"
    (other / "images").mkdir(parents=True)
    (other / "images" / "holiday.jpg").write_bytes(b"a photo")
    with pytest.raises(OutputError, match="holds other files"):
        sample_to_folder(video, track, other, Sampling())
