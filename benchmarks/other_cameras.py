"""The offsets under another camera, without and with it given (docs/results.md "Other cameras").

    .venv/bin/signhunter synth /tmp/cam/w90 --segments 2 --frames 30 --seed 5003 --hfov 90
    .venv/bin/signhunter detect /tmp/cam/w90 -o /tmp/cam/net90.parquet --offsets network
    .venv/bin/python -m benchmarks.other_cameras /tmp/cam/w90 /tmp/cam/net90.parquet --hfov 90

Takes one ``detect --offsets network`` table (the boxes, classes and the GPS subnet's own
offsets: what every offset source is computed from) and recomputes the offsets of each source
(network, size, fused) with the trained camera (what ``detect`` does without ``--hfov``) and
with the world's camera (``detect --hfov``), through the functions ``detect`` calls
(:func:`signhunter.detect.camera_offsets.camera_offsets`), plus the fusion with the network's
error inflated (leaning on the size prior). Prints, per variant, the GPS error of the true
detections (as ``signhunter evaluate-detector``) and the range error against the truth (median
of ``log(forward / Z)``, and its robust standard deviation).
"""

from __future__ import annotations

import argparse

import numpy as np


def main(argv=None) -> None:
    from signhunter.detect.camera import from_hfov, trained_camera
    from signhunter.detect.camera_offsets import camera_offsets
    from signhunter.detect.evaluation import evaluate_detections, true_detections
    from signhunter.detect.ranging import read_range_model
    from signhunter.detect.stage import finish
    from signhunter.geo import CAMERA_POSE, float_columns, position_to_offset
    from signhunter.io.segments import read_survey
    from signhunter.tables import read_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("world")
    ap.add_argument("detections", help="a detect --offsets network table of the world")
    ap.add_argument("--hfov", type=float, required=True, help="the world's field of view")
    ap.add_argument("--model", default="signhunter/weights/detector", help="holds range.json")
    args = ap.parse_args(argv)

    rm = read_range_model(args.model)
    net = read_table(args.detections, "detections")
    sv = read_survey([args.world])
    w, h = int(sv.frames["width"].iloc[0]), int(sv.frames["height"].iloc[0])
    boxes = net[["x1", "y1", "x2", "y2"]].to_numpy(np.float64)
    labels = net["label"].to_numpy()
    fn, ln = net["forward_m"].to_numpy(np.float64), net["left_m"].to_numpy(np.float64)
    print("| camera | offsets | median GPS error (m) | mean | p90 | true dets | range bias | sd |")
    print("|---|---|---|---|---|---|---|---|")
    cams = (("trained (none given)", trained_camera(w, h)), ("--hfov", from_hfov(w, h, args.hfov)))
    for name, cam in cams:
        for src in ("network", "size", "fused"):
            sigmas = (None, 0.5, 1.0) if src == "fused" and not cam.is_trained() else (None,)
            for sig in sigmas:
                f, left = camera_offsets(src, rm, cam, boxes, labels, w, h, fn, ln, sig)
                d = net.drop(columns=["detection_id", "lat", "lon"]).copy()
                d["forward_m"], d["left_m"] = f.astype(np.float32), left.astype(np.float32)
                d = finish(d, "spherical", "det_score" in d.columns)
                g = evaluate_detections(d, sv.annotations, sv.frames)["gps_error"]
                tp = true_detections(d, sv.annotations)
                dd = d.set_index("detection_id").loc[tp["detection_id"]]
                z, _ = position_to_offset(
                    *float_columns(dd, *CAMERA_POSE), *float_columns(tp, "truth_lat", "truth_lon")
                )
                rel = np.log(dd["forward_m"].to_numpy(np.float64) / np.asarray(z))
                bias = float(np.median(rel))
                sd = 1.4826 * float(np.median(np.abs(rel - bias)))
                what = src if sig is None else f"{src}, network sd {sig:g}"
                print(
                    f"| {name} | {what} | {g['median_m']:.2f} | {g['mean_m']:.2f} | "
                    f"{g['p90_m']:.2f} | {g['n']} | {bias:+.3f} | {sd:.3f} |"
                )


if __name__ == "__main__":
    main()
