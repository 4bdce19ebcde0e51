"""What int8 costs: accuracy and speed of ``detect --runtime onnx-int8`` against torch and onnx.

    .venv/bin/python -m benchmarks.detect_int8 [--world data/test] [--segments 3] [--every 3]
        [--real DIR] [--threads 1] [--json OUT.json]

Held-out frames: every ``--every``-th frame of the first ``--segments`` segments of the unseen
synthetic test world (``signhunter synth data/test --segments 6 --frames 60 --seed 2000``,
docs/results.md) and, where it is found, GTSDB's held-out blocks 2, 7 and 9 (images 100-149,
350-399, 450-499 of ``shared/data/gtsdb-train``, never trained on; every ``--every``-th one, box
only). The int8 export is calibrated on a synthetic world of another seed (the default of
``export-model --int8``), never on these frames. Each runtime runs the detect stage on the same
frames at a 0.05 cut (AP needs the low scores), one process, the same threads; reported: mAP@0.5
and the class-agnostic AP@0.5 (and recall / precision at detect's 0.5 cut), median GPS error
of the true detections, and seconds per frame of the whole stage.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from benchmarks.detect_profile import find_real

HELD_OUT_BLOCKS = (2, 7, 9)  # GTSDB's blocks of 50 images kept out of training (docs/models.md)


def _subset(survey, every: int, keep=None):
    frames = survey.frames
    if keep is not None:
        frames = frames[frames["image"].map(keep)]
    frames = frames.iloc[::every].reset_index(drop=True)
    key = set(zip(frames["segment"], frames["image"], strict=True))
    ann = survey.annotations
    ann = ann[[k in key for k in zip(ann["segment"], ann["image"], strict=True)]]
    return frames, ann.reset_index(drop=True)


def _gtsdb_held_out(name: str) -> bool:
    stem = Path(name).stem
    return stem.isdigit() and int(stem) // 50 in HELD_OUT_BLOCKS


def run(args) -> dict:
    import torch

    from signhunter.detect.config import DetectConfig
    from signhunter.detect.evaluation import agnostic_figures, evaluate_detections
    from signhunter.detect.runtime import load_runtime
    from signhunter.detect.stage import detect
    from signhunter.detect.weights import load_model
    from signhunter.io.segments import find_segments, read_survey

    torch.set_num_threads(args.threads)
    model, info = load_model()
    world = sorted(p for p in Path(args.world).glob("seg_*") if p.is_dir())[: args.segments]
    sets = {"synthetic test world": (read_survey(find_segments(world)), None, False)}
    real = args.real or find_real(Path(__file__).resolve().parent.parent)
    if real is not None:
        real = real.parent if real.name == "images" else real
        survey = read_survey(find_segments([real]), keep_unplaced=True)
        sets["GTSDB held-out blocks"] = (survey, _gtsdb_held_out, True)
    out = {"threads": args.threads, "sets": {}}
    with tempfile.TemporaryDirectory() as cache:
        runtimes = {
            name: load_runtime(name, model, info.path, args.threads, cache_dir=Path(cache))
            for name in args.runtimes
        }
        for label, (survey, keep, boxes_only) in sets.items():
            frames, ann = _subset(survey, args.every, keep)
            rows = out["sets"][label] = {"frames": len(frames), "truth": len(ann)}
            cfg = DetectConfig(
                score_threshold=0.05, num_workers=0, batch_size=1, boxes_only=boxes_only
            )
            for name, dense in runtimes.items():
                t = time.perf_counter()
                res = detect(frames, survey.roots, model, cfg, dense=dense)
                dets = res.table if hasattr(res, "table") else res.detections
                sec = (time.perf_counter() - t) / max(1, len(frames))
                if boxes_only:
                    fig = {"agnostic": agnostic_figures(dets, ann, frames, 0.5)}
                else:
                    fig = evaluate_detections(dets, ann, frames, cut=0.5)
                ag = fig["agnostic"]
                rows[name] = {
                    "map50": fig.get("map50"),
                    "agnostic_ap50": ag.get("ap50"),
                    "recall_at_cut": ag.get("recall"),
                    "precision_at_cut": ag.get("precision"),
                    "gps_median_m": (fig.get("gps_error") or {}).get("median_m"),
                    "s_per_frame": sec,
                }
    return out


def table(r: dict) -> str:
    lines = []
    for label, rows in r["sets"].items():
        lines += [
            f"\n{label}: {rows['frames']} frames, {rows['truth']} boxes, {r['threads']} thread(s)",
            "| runtime | mAP@0.5 | agnostic AP@0.5 | recall / precision at 0.5 | median GPS "
            "error | s/frame (detect stage) | vs torch |",
            "|---|---|---|---|---|---|---|",
        ]
        base = rows["torch"]["s_per_frame"] if "torch" in rows else None

        def f(x, fmt="{:.3f}"):
            return "-" if x is None else fmt.format(x)

        for name, x in rows.items():
            if not isinstance(x, dict):
                continue
            ratio = f"{x['s_per_frame'] / base:.2f}x" if base else "-"
            lines.append(
                f"| {name} | {f(x['map50'])} | {f(x['agnostic_ap50'])} | "
                f"{f(x['recall_at_cut'])} / {f(x['precision_at_cut'])} | "
                f"{f(x['gps_median_m'], '{:.2f} m')} | {x['s_per_frame']:.2f} | {ratio} |"
            )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", type=Path, default=Path("data/test"))
    ap.add_argument("--segments", type=int, default=3)
    ap.add_argument("--every", type=int, default=3)
    ap.add_argument("--real", type=Path, default=None)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--runtimes", nargs="+", default=["torch", "onnx", "onnx-int8"])
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    result = run(args)
    print(table(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
