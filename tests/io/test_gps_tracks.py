"""GPS tracks: GPX, NMEA (checksums), CSV, and interpolation by time (headings on the circle)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import video_inputs as vi

from signhunter.errors import InputError
from signhunter.geo import haversine_m
from signhunter.io.gps_tracks import GpsTrack, read_track, track_beside


def test_gpx_points_and_interpolation_north_at_10_m_per_s(tmp_path):
    track = read_track(vi.write_gpx(tmp_path / "d.gpx", vi.north_track(n=6, speed=10.0)))
    assert len(track) == 6 and track.clock == "utc" and track.start_s == vi.T0
    lat, lon, heading = track.at([vi.T0 + 2.5, vi.T0 + 5.0])
    # 2.5 s at 10 m/s: 25 m north; the last point is inside the span
    assert haversine_m(vi.LAT0, vi.LON0, lat[0], lon[0]) == pytest.approx(25.0, abs=1e-6)
    assert lat[1] == pytest.approx(vi.north_lat(50.0), abs=1e-12)
    assert np.allclose(heading, 0.0, atol=1e-6) or np.allclose(heading % 360, 0.0, atol=1e-6)


def test_outside_the_span_is_nan(tmp_path):
    track = read_track(vi.write_gpx(tmp_path / "d.gpx", vi.north_track(n=3)))
    lat, lon, heading = track.at([vi.T0 - 0.1, vi.T0 + 2.1])
    assert np.isnan(lat).all() and np.isnan(lon).all() and np.isnan(heading).all()


def test_gpx_course_is_the_heading_and_wraps_359_to_1(tmp_path):
    pts = [(vi.T0, vi.LAT0, vi.LON0, 359.0), (vi.T0 + 1, vi.north_lat(10), vi.LON0, 1.0)]
    track = read_track(vi.write_gpx(tmp_path / "d.gpx", pts, version="1.0"))
    assert list(track.heading) == [359.0, 1.0]
    _, _, h = track.at([vi.T0 + 0.5, vi.T0 + 0.25, vi.T0 + 0.75])
    # through north, never through 180: halfway is 0, a quarter 359.5, three quarters 0.5
    assert h[0] % 360 == pytest.approx(0.0, abs=1e-9) or h[0] == pytest.approx(360.0)
    assert h[1] == pytest.approx(359.5) and h[2] == pytest.approx(0.5)


def test_heading_without_course_is_the_bearing_of_travel(tmp_path):
    # east at 10 m/s: the bearing is 90 degrees
    pts = [
        (
            vi.T0 + i,
            vi.LAT0,
            vi.LON0 + math.degrees(10 * i / vi.R) / math.cos(math.radians(vi.LAT0)),
        )
        for i in range(4)
    ]
    track = read_track(vi.write_gpx(tmp_path / "d.gpx", pts))
    assert np.isnan(track.heading).all()
    _, _, h = track.at([vi.T0 + 1.5])
    assert h[0] == pytest.approx(90.0, abs=0.1)


def test_gpx_without_points_is_one_line(tmp_path):
    path = tmp_path / "empty.gpx"
    path.write_text(vi.gpx_text([]))
    with pytest.raises(InputError, match="no track points with a time") as err:
        read_track(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_gpx_with_entities_is_refused(tmp_path):
    path = tmp_path / "bomb.gpx"
    path.write_text('<?xml version="1.0"?><!DOCTYPE g [<!ENTITY a "aaaa">]><gpx>&a;</gpx>')
    with pytest.raises(InputError, match="not a readable GPX"):
        read_track(path)


def test_nmea_rmc_gga_and_bad_checksums_are_counted_and_skipped(tmp_path):
    lines = []
    for i in range(4):
        t, lat = vi.T0 + i, vi.north_lat(10.0 * i)
        lines.append(vi.rmc(t, lat, vi.LON0, course=0.0))
        lines.append(vi.gga(t, lat, vi.LON0))
    bad = vi.rmc(vi.T0 + 4, vi.north_lat(40.0), vi.LON0)
    lines.append(bad[:-2] + ("00" if bad[-2:] != "00" else "11"))  # a wrong checksum
    lines.append(vi.rmc(vi.T0 + 5, vi.north_lat(50.0), vi.LON0)[:-3])  # cut: no checksum
    lines.append(vi.rmc(vi.T0 + 6, vi.north_lat(60.0), vi.LON0, ok=False))  # void
    lines.append("$GPGSV,3,1,11*00")  # another sentence: ignored, not counted
    path = tmp_path / "d.nmea"
    path.write_text("\n".join(lines) + "\n")
    track = read_track(path)
    assert len(track) == 4 and track.clock == "utc"
    assert dict(track.skipped) == {"bad checksum": 2, "no fix": 1}
    assert track.time_s[0] == pytest.approx(vi.T0)
    assert track.lat[3] == pytest.approx(vi.north_lat(30.0), abs=1e-7)
    assert track.lon[0] == pytest.approx(vi.LON0, abs=1e-7)
    assert list(track.heading) == [0.0] * 4


def test_nmea_gga_only_counts_seconds_of_the_day(tmp_path):
    path = tmp_path / "d.nmea"
    path.write_text("\n".join(vi.gga(vi.T0 + i, vi.north_lat(i), vi.LON0) for i in range(3)))
    track = read_track(path)
    assert track.clock == "day" and track.start_s == pytest.approx(10 * 3600.0)


def test_nmea_with_no_good_sentence_is_one_line(tmp_path):
    path = tmp_path / "d.nmea"
    path.write_text(vi.rmc(vi.T0, vi.LAT0, vi.LON0)[:-2] + "ZZ\n")
    with pytest.raises(InputError, match="1 bad checksum"):
        read_track(path)


def test_csv_track_iso_and_video_seconds(tmp_path):
    iso = tmp_path / "a.csv"
    iso.write_text(
        "time,lat,lon,heading\n"
        + "".join(
            f"{vi.iso(vi.T0 + i)},{vi.north_lat(10 * i)!r},{vi.LON0},{i * 10}\n" for i in range(3)
        )
        + "garbage,row,x,\n"
    )
    track = read_track(iso)
    assert track.clock == "utc" and track.start_s == pytest.approx(vi.T0)
    assert list(track.heading) == [0.0, 10.0, 20.0] and dict(track.skipped) == {"bad row": 1}
    rel = tmp_path / "b.csv"
    rel.write_text("Time,Lat,Lon\n0,44.0,-73.0\n1.5,44.0001,-73.0\n")
    track = read_track(rel)
    assert track.clock == "video" and list(track.time_s) == [0.0, 1.5]


def test_csv_track_without_a_column_is_one_line(tmp_path):
    path = tmp_path / "a.csv"
    path.write_text("t,lat,lon\n0,1,2\n")
    with pytest.raises(InputError, match=r"without column\(s\) time: expected time, lat, lon"):
        read_track(path)


def test_track_is_validated_on_construction():
    with pytest.raises(InputError, match="unequal lengths"):
        GpsTrack(np.array([0.0, 1.0]), np.array([1.0]), np.array([1.0, 2]), np.array([0.0, 0]))
    with pytest.raises(InputError, match="strictly increasing"):
        GpsTrack(np.array([1.0, 1.0]), np.ones(2), np.ones(2), np.full(2, np.nan))
    with pytest.raises(InputError, match=r"\|lat\| <= 90"):
        GpsTrack(np.array([0.0, 1.0]), np.array([91.0, 0]), np.ones(2), np.full(2, np.nan))
    with pytest.raises(InputError, match="at least 2 GPS points"):
        GpsTrack(np.array([0.0]), np.ones(1), np.ones(1), np.zeros(1))
    with pytest.raises(InputError, match=r"\[0, 360\)"):
        GpsTrack(np.array([0.0, 1.0]), np.ones(2), np.ones(2), np.array([0.0, 400.0]))


def test_the_track_beside_a_video(tmp_path):
    video = tmp_path / "drive.mp4"
    video.write_bytes(b"")
    assert track_beside(video) is None
    (tmp_path / "drive.csv").write_text("")
    assert track_beside(video) == tmp_path / "drive.csv"
    (tmp_path / "drive.GPX").write_text("")
    assert track_beside(video) == tmp_path / "drive.GPX"  # GPX before NMEA before CSV


def test_bearing_of_travel_is_that_of_photo_folders_stops_included():
    from signhunter.io.trajectory import headings_from_track

    metres = np.cumsum([0, 5, 0.2, 0.0, 0.3, 8, 12, 0, 0, 6, 0.4])  # stops and creeping
    east = np.cumsum([0, 1, 0, 0, 0, -3, 4, 0, 0, 2, 0])
    lat = vi.north_lat(0) + np.degrees(metres / vi.R)
    lon = vi.LON0 + np.degrees(east / vi.R / math.cos(math.radians(vi.LAT0)))
    track = GpsTrack(np.arange(len(lat), dtype=float), lat, lon, np.full(len(lat), np.nan))
    got = [track.point_heading(i) for i in range(len(lat))]
    assert np.allclose(got, headings_from_track(lat, lon), equal_nan=True)
    still = GpsTrack(np.arange(3.0), np.full(3, 44.0), np.full(3, -73.0), np.full(3, np.nan))
    assert np.isnan(still.heading_at([0.5])).all()  # never moved: no heading
