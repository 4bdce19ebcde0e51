"""The detector on real photographs: class-agnostic AP@0.5 overall and per size, recall and
precision at detect's cut, on box-only sets (GTSDB, COCO, YOLO, VOC).

    .venv/bin/python -m benchmarks.real_images [--model DIR] [--data ../shared/data/gtsdb-train]
        [--held-out-only] [--threads 2] [--json out.json] [--detections-dir runs/real]

``--held-out-only`` scores only the blocks of each set that the model held out in training (the
model's ``provenance.test_segments``, ``SET#KKK``; see docs/detector.md), so a set it trained on
can be scored on images no model and no default was chosen on; ``--split-model DIR`` takes the
blocks of another model (to score an older model on the same images). Every other set is
scored whole.
Detects once per set at 0.05 (the precision-recall curve needs the tail) and prints a Markdown
table (docs/results.md quotes it).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from signhunter.detect.config import DetectConfig
from signhunter.detect.evaluation import agnostic_figures
from signhunter.detect.split import BLOCK_SEP, cut_blocks
from signhunter.detect.stage import detect
from signhunter.detect.weights import load_model, read_info
from signhunter.io.segments import read_survey
from signhunter.tables import read_table, write_table


def held_out_frames(survey, test_segments: list[str], block_frames: int):
    """The frames (and annotations) of ``survey`` in the held-out blocks ``SET#KKK``."""
    frames, ann, _ = cut_blocks(survey.frames, survey.annotations, survey.roots, block_frames)
    wanted = set(test_segments)
    keep_f = frames["segment"].isin(wanted).to_numpy()
    keep_a = ann["segment"].isin(wanted).to_numpy()
    parent = {s: s.rsplit(BLOCK_SEP, 1)[0] for s in wanted}
    f = frames[keep_f].assign(segment=lambda d: d["segment"].map(parent))
    a = ann[keep_a].assign(segment=lambda d: d["segment"].map(parent))
    return f.reset_index(drop=True), a.reset_index(drop=True)


def score_set(path: Path, model, split_info, held_out_only: bool, cut: float, cache: Path | None):
    survey = read_survey([path])
    frames, ann = survey.frames, survey.annotations
    if held_out_only:
        prov = split_info.provenance
        tc = prov.get("train_config") or {}
        frames, ann = held_out_frames(
            survey, list(prov.get("test_segments") or []), tc.get("block_frames", 50)
        )
    out = (
        None
        if cache is None
        else cache / f"{path.name}{'-heldout' if held_out_only else ''}.parquet"
    )
    if out is not None and out.is_file():
        dets = read_table(out, "detections")
    else:
        res = detect(
            frames,
            survey.roots,
            model,
            DetectConfig(score_threshold=0.05, boxes_only=True, num_workers=0),
        )
        dets = res.table
        if out is not None:
            out.parent.mkdir(parents=True, exist_ok=True)
            write_table(dets, out, "detections", metadata={"stage": "benchmark"})
    fig = agnostic_figures(dets, ann, frames, cut)
    fig["n_frames"] = int(len(frames))
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=None)
    ap.add_argument("--data", type=Path, action="append", default=None)
    ap.add_argument("--held-out-only", action="store_true")
    ap.add_argument("--split-model", type=Path, default=None)
    ap.add_argument("--cut", type=float, default=DetectConfig().score_threshold)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--detections-dir", type=Path, default=None)
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)
    model, info = load_model(args.model)
    split_info = info if args.split_model is None else read_info(args.split_model)
    data = args.data or [Path("../shared/data/gtsdb-train")]
    rows, out = [], {}
    for path in data:
        t0 = time.perf_counter()
        fig = score_set(path, model, split_info, args.held_out_only, args.cut, args.detections_dir)
        fig["seconds"] = time.perf_counter() - t0
        out[str(path)] = fig
        rows.append((str(path), fig))

    def f(v):
        return "-" if v is None else f"{v:.3f}"

    print(
        f"| set | frames | boxes | AP@0.5 | small | medium | large | recall @{args.cut:g} | "
        f"precision @{args.cut:g} |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, fig in rows:
        b = fig["by_size"]
        print(
            f"| {name} | {fig['n_frames']} | {fig['n_truth']} | {f(fig['ap50'])} | "
            f"{f(b['small']['ap50'])} ({b['small']['n_truth']}) | {f(b['medium']['ap50'])} "
            f"({b['medium']['n_truth']}) | {f(b['large']['ap50'])} ({b['large']['n_truth']}) | "
            f"{f(fig['recall'])} | {f(fig['precision'])} |"
        )
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
