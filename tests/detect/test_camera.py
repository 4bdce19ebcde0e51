"""The survey camera (signhunter.detect.camera) and the offsets under it (camera_offsets)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from signhunter.detect import ranging
from signhunter.detect.camera import (
    TRAINED_FOCAL_PX,
    Camera,
    focal_from_exif,
    focal_from_hfov,
    from_hfov,
    read_camera_file,
    resolve_cameras,
    trained_camera,
)
from signhunter.detect.camera_offsets import camera_offsets
from signhunter.errors import ConfigError, InputError
from signhunter.io.exif import ExifLens


def _range_model():
    # fitted focal 1517.9 px; K in pixels of the trained camera (as the shipped range.json)
    return ranging.RangeModel(
        k={"R1-1": 1200.0}, k_default=1000.0, focal_px=1517.9, camera_focal_px=TRAINED_FOCAL_PX
    )


def test_focal_from_hfov_is_half_width_over_tan_half_angle():
    assert focal_from_hfov(1920, 90) == pytest.approx(960.0)
    assert focal_from_hfov(1920, 65) == pytest.approx(960.0 / math.tan(math.radians(32.5)))
    assert TRAINED_FOCAL_PX == pytest.approx(1506.898, abs=1e-3)
    assert from_hfov(1280, 720, 60).fx == pytest.approx(640.0 / math.tan(math.radians(30)))


def test_focal_from_exif_35mm_equivalent_and_focal_plane():
    # f_px = f35 * W / 36
    assert focal_from_exif(ExifLens(4000, 3000, focal_35mm=26.0)) == pytest.approx(26 * 4000 / 36)
    # f_mm * px/mm, counted at PixelXDimension and scaled to the photo's width
    lens = ExifLens(2000, 1500, focal_mm=4.0, plane_px_per_mm=500.0, plane_width_px=4000)
    assert focal_from_exif(lens) == pytest.approx(4.0 * 500.0 * 2000 / 4000)
    assert focal_from_exif(ExifLens(100, 100, focal_mm=4.0)) is None  # no sensor size


def test_bearing_zero_at_the_principal_point_and_45_at_the_edge_of_90_degrees():
    cam = from_hfov(1920, 1080, 90.0)
    assert cam.bearing_deg([960.0, 1920.0, 0.0]) == pytest.approx([0.0, 45.0, -45.0])
    off = Camera(1920, 1080, 1000.0, 1000.0, 900.0, 500.0)
    assert off.bearing_deg(900.0) == pytest.approx(0.0)


def test_a_box_at_the_principal_point_has_no_lateral_offset():
    cam = Camera(1920, 1080, 1000.0, 1000.0, 900.0, 500.0)
    box = np.array([[890.0, 480.0, 910.0, 520.0]])
    for source in ("network", "size", "fused"):
        fwd, left = camera_offsets(
            source, _range_model(), cam, box, ["R1-1"], 1920, 1080, [30.0], [4.0]
        )
        assert fwd[0] > 0 and left[0] == pytest.approx(0.0, abs=1e-9)


def test_the_size_prior_rescales_k_by_the_focal_length():
    cam = from_hfov(1920, 1080, 90.0)  # f 960 px
    h = 40.0
    box = np.array([[1000.0, 300.0, 1030.0, 300.0 + h]])
    fwd, left = camera_offsets("size", _range_model(), cam, box, ["R1-1"], 1920, 1080, [1], [0])
    k_new = 1200.0 * 960.0 / TRAINED_FOCAL_PX  # K_new = K * f_new / f_prior
    assert fwd[0] == pytest.approx(k_new / h)
    assert left[0] == pytest.approx(-(1015.0 - 960.0) / 960.0 * fwd[0])
    # the network's range scales the same way; its lateral offset follows the bearing ray
    fn, ln = camera_offsets("network", None, cam, box, ["R1-1"], 1920, 1080, [50.0], [9.0])
    assert fn[0] == pytest.approx(50.0 * 960.0 / TRAINED_FOCAL_PX)
    assert ln[0] == pytest.approx(-(55.0 / 960.0) * fn[0])


def test_the_trained_camera_changes_nothing():
    model = _range_model()
    boxes = np.array([[100.0, 200.0, 130.0, 240.0], [1500.0, 0.0, 1540.0, 50.0]])
    args = (boxes, ["R1-1", "X"], 1920, 1080, np.array([20.0, 9.0]), np.array([3.0, -1.0]))
    cam = trained_camera(1920, 1080)
    assert cam.is_trained() and not trained_camera(1280, 720).is_trained()
    for source in ("network", "size", "fused"):
        got = camera_offsets(source, model, cam, *args)
        want = ranging.apply_offsets(source, model, *args)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


def test_undistortion_matches_opencv():
    import cv2

    cam = Camera(1920, 1080, 1000.0, 1000.0, 960.0, 540.0, (-0.3, 0.1, 0.0, 0.0))
    u, v = np.array([100.0, 1800.0]), np.array([100.0, 900.0])
    x, y = cam.normalized(u, v)
    want = cv2.undistortPoints(
        np.stack([u, v], 1).reshape(-1, 1, 2), cam.matrix, np.array(cam.distortion)
    ).reshape(-1, 2)
    np.testing.assert_allclose(np.stack([x, y], 1), want, rtol=1e-12)
    naive = (u - 960.0) / 1000.0
    assert (np.abs(x) > np.abs(naive)).all()  # barrel distortion pulled the corners in
    edge = cam.bearing_deg(np.array([0.0, 960.0]))  # rows default to the principal point's
    assert edge[1] == pytest.approx(0.0) and edge[0] < -math.degrees(math.atan(0.96))


def test_scaled_to_a_resize_and_refused_for_a_crop():
    cam = Camera(1920, 1080, 1200.0, 1200.0, 950.0, 530.0)
    half = cam.scaled_to(960, 540)
    assert (half.fx, half.cx, half.cy) == (600.0, 475.0, 265.0)
    with pytest.raises(ConfigError, match="1920x1080 frames, these are 1000x1000"):
        cam.scaled_to(1000, 1000)


def _write(tmp_path, doc):
    p = tmp_path / "camera.json"
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def test_camera_file_reads_fx_or_hfov_and_distortion(tmp_path):
    cam = read_camera_file(
        _write(
            tmp_path,
            {
                "width": 1920,
                "height": 1080,
                "fx": 1100,
                "cx": 950.5,
                "distortion": {"k1": -0.1, "k2": 0.02, "p1": 0, "p2": 0},
                "mount_height_m": 1.6,
            },
        )
    )
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (1100.0, 1100, 950.5, 540.0)
    assert cam.distortion == (-0.1, 0.02, 0, 0) and cam.source == "camera file"
    wide = read_camera_file(_write(tmp_path, {"width": 1920, "height": 1080, "hfov_deg": 90}))
    assert wide.fx == pytest.approx(960.0) and "from --camera" in wide.describe()


@pytest.mark.parametrize(
    "doc, message",
    [
        ("{not json", "not JSON"),
        ([1, 2], "expected a JSON object of camera fields, got list"),
        ({"width": 1920, "fx": 1000}, "missing height"),
        ({"width": 1920, "height": 1080}, "expected fx (pixels) or hfov_deg"),
        ({"width": 1920, "height": 1080, "fx": -5}, "fx: expected a finite number > 0, got -5"),
        ({"width": 1920, "height": 1080, "fx": "wide"}, "fx: expected a number, got 'wide'"),
        ({"width": 1920.5, "height": 1080, "fx": 900}, "width: expected a whole number"),
        ({"width": 1920, "height": 1080, "fx": 900, "cx": 3000}, "cx: expected a finite number"),
        ({"width": 1920, "height": 1080, "fx": 900, "distortion": [0.1]}, "4 or 5 numbers"),
        ({"width": 1920, "height": 1080, "fx": 900, "focal": 3}, "unknown field(s) focal"),
        ({"width": 1920, "height": 1080, "fx": 900, "hfov_deg": 60}, "not both"),
    ],
)
def test_camera_file_errors_are_one_line_naming_the_file(tmp_path, doc, message):
    path = _write(tmp_path, doc)
    with pytest.raises(InputError) as err:
        read_camera_file(path)
    text = str(err.value)
    assert text.startswith(f"{path}: ") and message in text and "\n" not in text


def test_resolve_cameras_in_order_file_hfov_trained(tmp_path):
    frames = pd.DataFrame(
        {"segment": ["a", "a", "b"], "image": ["x.jpg"] * 3, "width": 1280, "height": 720}
    )
    roots = {"a": tmp_path, "b": tmp_path}  # no images: no EXIF to read
    trained = resolve_cameras(frames, roots)
    assert trained.all_trained() is False  # 65 deg across 1280 px is not the 1920 px camera
    assert trained.for_frame("a", 1280, 720).fx == pytest.approx(TRAINED_FOCAL_PX * 1280 / 1920)
    assert (
        trained.describe() == "camera 65.0 deg, f 1005 px at 1280x720: the trained one, none given"
    )
    hfov = resolve_cameras(frames, roots, hfov_deg=90)
    assert hfov.for_frame("b", 1280, 720).fx == pytest.approx(640.0)
    assert hfov.describe() == "camera 90.0 deg, f 640 px at 1280x720 from --hfov"
    f = _write(tmp_path, {"width": 1920, "height": 1080, "fx": 1500})
    given = resolve_cameras(frames, roots, camera_file=f)
    assert given.for_frame("a", 1280, 720).fx == pytest.approx(1000.0)  # a resize of it
    assert set(given.metadata()) == {"a", "b"} and given.metadata()["a"]["source"] == "camera file"
    with pytest.raises(ConfigError, match="not both"):
        resolve_cameras(frames, roots, camera_file=f, hfov_deg=90)
    square = _write(tmp_path, {"width": 1000, "height": 1000, "fx": 800})
    with pytest.raises(InputError, match="camera.json: the camera is for 1000x1000 frames"):
        resolve_cameras(frames, roots, camera_file=square)


def test_resolve_cameras_reads_the_exif_focal_length(tmp_path):
    from PIL import Image

    exif = Image.Exif()
    exif.get_ifd(0x8769)[41989] = 24  # FocalLengthIn35mmFilm
    Image.new("RGB", (360, 240)).save(tmp_path / "x.jpg", exif=exif)
    frames = pd.DataFrame({"segment": ["a"], "image": ["x.jpg"], "width": 360, "height": 240})
    cams = resolve_cameras(frames, {"a": tmp_path})
    cam = cams.for_frame("a", 360, 240)
    assert cam.source == "exif" and cam.fx == pytest.approx(24 * 360 / 36)
    assert "from EXIF" in cams.describe()


def test_the_run_key_holds_a_camera_other_than_the_trained_one():
    """Parts detected for another camera are never reused; the trained camera keeps the key."""
    from signhunter.detect.config import DetectConfig
    from signhunter.detect.parts import run_key

    frames = pd.DataFrame(
        {
            "segment": ["a"],
            "image": ["x.jpg"],
            "frame": [0],
            "camera_lat": [44.0],
            "camera_lon": [-73.0],
            "camera_heading": [10.0],
            "width": [1920],
            "height": [1080],
        }
    )
    cfg = DetectConfig(num_workers=0)
    base = run_key(frames, "m", cfg, ["sign"])
    assert run_key(frames, "m", cfg, ["sign"], resolve_cameras(frames, {})) == base
    wide = run_key(frames, "m", cfg, ["sign"], resolve_cameras(frames, {}, hfov_deg=90))
    assert wide != base


def test_distorted_boxes_are_ranged_and_beared_from_undistorted_points():
    import cv2

    cam = Camera(1920, 1080, 1000.0, 1000.0, 960.0, 540.0, (-0.3, 0.1, 0.0, 0.0))
    box = np.array([[1700.0, 200.0, 1740.0, 260.0]])
    pts = np.array([[[1720.0, 230.0]], [[1720.0, 200.0]], [[1720.0, 260.0]]])
    n = cv2.undistortPoints(pts, cam.matrix, np.array(cam.distortion)).reshape(-1, 2)
    h_trained = (n[2, 1] - n[1, 1]) * TRAINED_FOCAL_PX
    fwd, left = camera_offsets("size", _range_model(), cam, box, ["R1-1"], 1920, 1080, [1], [0])
    assert fwd[0] == pytest.approx(1200.0 / h_trained)
    assert left[0] == pytest.approx(-n[0, 0] * fwd[0])


def test_a_size_prior_fitted_on_another_camera_rescales_from_its_own_focal_length():
    """Without the exact camera focal (a range.json fitted by train range on one's own frames),
    K is in pixels of the fitted focal_px: 1200 * 960 / 800 at 90 degrees across 1920 px."""
    own = ranging.RangeModel(k={"R1-1": 1200.0}, k_default=1000.0, focal_px=800.0)
    assert own.reference_focal_px == 800.0
    cam = from_hfov(1920, 1080, 90.0)  # f 960 px
    box = np.array([[1000.0, 300.0, 1030.0, 340.0]])
    fwd, _ = camera_offsets("size", own, cam, box, ["R1-1"], 1920, 1080, [1], [0])
    assert fwd[0] == pytest.approx(1200.0 * 960.0 / 800.0 / 40.0)
