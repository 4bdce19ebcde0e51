"""A tiny ARTS world for the detector's tests: straight drives, coloured square signs projected
through a pinhole camera, written with the readers' own ``annotation_xml``."""

from __future__ import annotations

import numpy as np

CLASSES = ("R1-1", "W1-1", "D3-1")
COLOURS = {"R1-1": (220, 30, 30), "W1-1": (240, 220, 20), "D3-1": (30, 160, 40)}
W, H = 192, 108
FOCAL = 0.8 * W
SIGN_M = 0.9


def project(forward, left):
    """Pinhole box (x1, y1, x2, y2) of a SIGN_M-square sign 1 m above the camera."""
    cx = W / 2 - FOCAL * left / forward
    cy = H / 2 - FOCAL * 1.0 / forward
    half = FOCAL * SIGN_M / forward / 2
    return cx - half, cy - half, cx + half, cy + half


def write_world(root, n_segments=2, n_frames=6, seed=0, lat0=44.0, lon0=-73.0):
    import cv2

    from signhunter.geo import offset_to_position, position_to_offset
    from signhunter.io.arts_xml import annotation_xml

    rng = np.random.default_rng(seed)
    paths = []
    for s in range(n_segments):
        seg = root / f"seg{s}"
        (seg / "Annotations").mkdir(parents=True)
        (seg / "JPEGImages").mkdir()
        heading = float(rng.uniform(0, 360))
        # segments 300 m apart so the geographic split can separate them
        start = offset_to_position(lat0, lon0, 90.0, 0.0, -300.0 * s)
        signs = []
        for k in range(6):
            fwd = 10.0 + 8.0 * k
            left = float(rng.choice([-1, 1]) * rng.uniform(3, 6))
            lat, lon = offset_to_position(start[0], start[1], heading, fwd, left)
            signs.append((f"{CLASSES[k % 3]}_{s}_{k}", CLASSES[k % 3], float(lat), float(lon)))
        for f in range(n_frames):
            cam = offset_to_position(start[0], start[1], heading, 6.0 * f, 0.0)
            cam_lat, cam_lon = float(cam[0]), float(cam[1])
            img = np.full((H, W, 3), 110, np.uint8)
            img[: H // 2] = (150, 180, 210)
            img = np.clip(img + rng.normal(0, 6, img.shape), 0, 255).astype(np.uint8)
            objects = []
            for sign_id, label, lat, lon in signs:
                fwd, left = position_to_offset(cam_lat, cam_lon, heading, lat, lon)
                if not 4.0 < fwd < 30.0:
                    continue
                x1, y1, x2, y2 = project(float(fwd), float(left))
                if x1 < 0 or y1 < 0 or x2 > W or y2 > H or x2 - x1 < 3:
                    continue
                cv2.rectangle(
                    img,
                    (int(round(x1)), int(round(y1))),
                    (int(round(x2)) - 1, int(round(y2)) - 1),
                    COLOURS[label],
                    -1,
                )
                objects.append(
                    {
                        "sign_id": sign_id,
                        "label": label,
                        "x1": x1,
                        "y1": y1,
                        "x2": x2,
                        "y2": y2,
                        "lat": lat,
                        "lon": lon,
                        "side": "left" if left > 0 else "right",
                    }
                )
            name = f"{f:06d}.jpg"
            cv2.imwrite(
                str(seg / "JPEGImages" / name), img[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 95]
            )
            xml = annotation_xml(name, W, H, cam_lat, cam_lon, heading, objects)
            (seg / "Annotations" / f"{f:06d}.xml").write_bytes(xml)
        paths.append(seg)
    return paths


def tiny_config(**kw):
    from signhunter.detect.config import DetectorConfig

    base = dict(
        classes=CLASSES,
        fpn_channels=16,
        head_convs=1,
        min_level=3,
        max_level=5,
        anchor_sizes=(8, 16, 32),
        backbone_norm="group",
    )
    base.update(kw)
    return DetectorConfig(**base)
