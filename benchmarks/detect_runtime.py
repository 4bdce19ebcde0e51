"""The steady per-frame cost of detect's dense part on torch, ONNX Runtime and OpenVINO.

    .venv/bin/python -m benchmarks.detect_runtime [--threads 1] [--frames 3] [--repeats 3]
        [--runtimes torch onnx openvino onnx-int8] [--json OUT.json]

One process, one thread count for every runtime (``torch.set_num_threads``, ONNX Runtime's
``intra_op_num_threads``, OpenVINO's ``INFERENCE_NUM_THREADS``), the shipped model, synthetic
1920x1080 town frames decoded once. Each runtime is loaded (the exports made into a temp
cache), warmed up on the first frame, then the runtimes take turns frame by frame, so load on
the machine falls on all of them alike; a frame's cost is its best of ``--repeats``. Reports
the dense part alone and the whole detector (transform + dense + anchors, decoding, NMS), as
seconds and as ratios against torch, and how far each runtime's kept detections are from
torch's (boxes in px, scores). A runtime whose package is missing is left out with a note;
``onnx-int8`` only with ``--runtimes ... onnx-int8`` (it quantizes first, a minute or so).
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

from benchmarks.detect_profile import best_of, cost_parser


def _max_diff(ref: list[dict], out: list[dict]) -> tuple[float, float, int]:
    """(max box px, max score, count difference) between two runs' kept detections, matched
    by the Hungarian algorithm on box distance."""
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    box = score = 0.0
    count = 0
    for a, b in zip(ref, out, strict=True):
        count += abs(len(a["boxes"]) - len(b["boxes"]))
        if not len(a["boxes"]) or not len(b["boxes"]):
            continue
        cost = np.abs(a["boxes"].numpy()[:, None] - b["boxes"].numpy()[None]).sum(-1)
        i, j = linear_sum_assignment(cost)
        box = max(box, float(np.abs(a["boxes"].numpy()[i] - b["boxes"].numpy()[j]).max()))
        score = max(score, float(np.abs(a["scores"].numpy()[i] - b["scores"].numpy()[j]).max()))
    return box, score, count


def run(names, threads: int, n_frames: int, repeats: int, threshold: float) -> dict:
    import torch

    from signhunter.detect.data import read_rgb
    from signhunter.detect.runtime import detect_batch, detector_of, load_runtime, prepare
    from signhunter.detect.weights import load_model
    from signhunter.errors import ConfigError
    from signhunter.synth.config import SynthConfig
    from signhunter.synth.generate import generate

    torch.set_num_threads(threads)
    model, info = load_model()
    det = detector_of(model).eval()
    det.score_thresh = threshold
    result = {"threads": threads, "frames": n_frames, "runtimes": {}, "missing": {}}
    with tempfile.TemporaryDirectory() as tmp, torch.inference_mode():
        generate(SynthConfig(segments=1, frames=n_frames, seed=11, environment="town"), tmp)
        paths = sorted(Path(tmp).glob("*/JPEGImages/*.jpg"))
        images = [torch.from_numpy(read_rgb(p)).permute(2, 0, 1).float() / 255 for p in paths]
        runtimes = {}
        for name in names:
            try:
                t = time.perf_counter()
                runtimes[name] = load_runtime(name, det, info.path, threads, cache_dir=Path(tmp))
                result["missing"].pop(name, None)
                result.setdefault("load_s", {})[name] = time.perf_counter() - t
            except ConfigError as err:
                result["missing"][name] = err.message
        batches = [prepare(det, [img])[0].tensors for img in images]
        for rt in runtimes.values():  # warm-up: first call, OpenVINO's compile for the shape
            detect_batch(det, rt, images[:1])
        dense = {k: [] for k in runtimes}
        whole = {k: [] for k in runtimes}
        outs = {k: [] for k in runtimes}
        for img, batch in zip(images, batches, strict=True):
            for name, rt in runtimes.items():
                dense[name].append(best_of(lambda rt=rt, b=batch: rt.run(b), repeats)[0])
                sec, out = best_of(lambda rt=rt, i=img: detect_batch(det, rt, [i]), repeats)
                whole[name].append(sec)
                outs[name].append(out[0])
    base_d = statistics.median(dense["torch"]) if "torch" in dense else None
    base_w = statistics.median(whole["torch"]) if "torch" in whole else None
    for name in runtimes:
        d, w = statistics.median(dense[name]), statistics.median(whole[name])
        row = {"dense_s": d, "detector_s": w}
        if base_d:
            row |= {"dense_ratio": d / base_d, "detector_ratio": w / base_w}
            box, score, count = _max_diff(outs["torch"], outs[name])
            row |= {"max_box_px": box, "max_score": score, "count_diff": count}
        result["runtimes"][name] = row
    return result


def table(r: dict) -> str:
    lines = [
        f"| runtime ({r['threads']} thread(s), {r['frames']} frames 1920x1080) | dense s/frame "
        "| vs torch | detector s/frame | vs torch | max box diff px | max score diff "
        "| count diff |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, x in r["runtimes"].items():
        lines.append(
            f"| {name} | {x['dense_s']:.3f} | {x.get('dense_ratio', float('nan')):.2f}x | "
            f"{x['detector_s']:.3f} | {x.get('detector_ratio', float('nan')):.2f}x | "
            f"{x.get('max_box_px', float('nan')):.2g} | {x.get('max_score', float('nan')):.2g} | "
            f"{x.get('count_diff', '-')} |"
        )
    for name, why in r["missing"].items():
        lines.append(f"\n{name}: left out ({why})")
    return "\n".join(lines)


def main() -> None:
    ap = cost_parser(__doc__)
    ap.add_argument("--runtimes", nargs="+", default=["torch", "onnx", "openvino"])
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    names = ["torch"] + [n for n in a.runtimes if n != "torch"]
    result = run(names, a.threads, a.frames, a.repeats, a.threshold)
    print(table(result))
    if a.json:
        a.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
