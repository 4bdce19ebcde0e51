"""detect's whole steady cost a 1920x1080 frame against the paper's detector, in one run.

    .venv/bin/python -m benchmarks.detect_vs_paper [--threads 1] [--frames 2] [--repeats 2]
        [--runtimes torch openvino onnx-int8] [--json OUT.json]

The paper's detector is torchvision's ResNet-50 FPN v2 RetinaNet with the GPS subnet
(``preset("paper")``) classifying the shipped model's classes in its head, as the paper's
one-stage detector does (ARTS v2 has 199 classes; the catalogue's 144 make its head cheaper,
so the ratio is if anything low); random weights, since the cost does not depend on them. The
shipped model runs the whole detect stage: decoding, the class-agnostic detector, the crop
classifier and the offsets, on each runtime asked for. Every entry runs :func:`detect` on the
same synthetic town frames, one frame at a time, the entries taking turns frame by frame (so
load on the machine falls on all alike); a frame's cost is its best of ``--repeats``. Reports
seconds a frame and the paper's time over each entry's (the issue's bar: >= 5x).
"""

from __future__ import annotations

import json
import statistics
import tempfile
from pathlib import Path

from benchmarks.detect_profile import best_of, cost_parser

PAPER = "paper R50-FPN v2 (torch)"


def run(names, threads: int, n_frames: int, repeats: int, threshold: float) -> dict:
    import torch

    from signhunter.detect.builders import build_model
    from signhunter.detect.config import DetectConfig, preset
    from signhunter.detect.runtime import load_runtime
    from signhunter.detect.stage import detect
    from signhunter.detect.weights import load_model
    from signhunter.io.segments import read_survey
    from signhunter.synth.config import SynthConfig
    from signhunter.synth.generate import generate

    torch.set_num_threads(threads)
    model, info = load_model()
    torch.manual_seed(0)
    paper = build_model(preset("paper", classes=tuple(model.classes)))
    shipped = DetectConfig(score_threshold=threshold, num_workers=0)  # its offsets: fused
    own = DetectConfig(score_threshold=threshold, num_workers=0, offsets="network")  # the paper's
    entries = {PAPER: (paper, None, own)}
    with tempfile.TemporaryDirectory() as tmp, torch.inference_mode():
        generate(SynthConfig(segments=1, frames=n_frames, seed=11, environment="town"), tmp)
        survey = read_survey([Path(tmp)])
        frames = survey.frames.reset_index(drop=True)
        for name in names:
            dense = load_runtime(name, model, info.path, threads, cache_dir=Path(tmp) / "cache")
            entries[name] = (model, dense, shipped)

        def once(entry, k):
            net, dense, config = entry
            return detect(frames.iloc[[k]], survey.roots, net, config, dense=dense)

        for entry in entries.values():  # warm-up: first call, OpenVINO's compile for the shape
            once(entry, 0)
        seconds = {name: [] for name in entries}
        found = {name: 0 for name in entries}
        for k in range(len(frames)):
            for name, entry in entries.items():
                sec, out = best_of(lambda e=entry, k=k: once(e, k), repeats)
                seconds[name].append(sec)
                found[name] += len(out.table)
    paper_s = statistics.median(seconds[PAPER])
    return {
        "threads": threads,
        "frames": n_frames,
        "classes": len(model.classes),
        "entries": {
            name: {
                "s_per_frame": statistics.median(s),
                "paper_over_this": paper_s / statistics.median(s),
                "detections": found[name],
            }
            for name, s in seconds.items()
        },
    }


def table(r: dict) -> str:
    lines = [
        f"| detect ({r['threads']} thread(s), {r['frames']} frames 1920x1080, "
        f"{r['classes']} classes) | s/frame | the paper's time over this |",
        "|---|---|---|",
    ]
    for name, x in r["entries"].items():
        label = name if name == PAPER else f"shipped, --runtime {name}"
        lines.append(f"| {label} | {x['s_per_frame']:.2f} | {x['paper_over_this']:.2f}x |")
    return "\n".join(lines)


def main() -> None:
    ap = cost_parser(__doc__)
    ap.add_argument("--runtimes", nargs="+", default=["torch"])
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    result = run(a.runtimes, a.threads, a.frames, a.repeats, a.threshold)
    print(table(result))
    if a.json:
        a.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
