"""Where a frame's time goes in ``detect``: seconds and FLOPs per part, on the shipped model.

    .venv/bin/python -m benchmarks.detect_profile [--threads 1] [--frames 3] [--repeats 3]
        [--real DIR] [--json OUT.json]

Frames: a synthetic town segment at 1920x1080 (``signhunter synth``'s generator, in a temp
folder) and, where it is found (``--real``, default ``shared/data/gtsdb-train/images`` beside or
above the repository), two real GTSDB photographs (1360x800). Each part of a frame is timed on
its own, in the order detect runs them, the best of ``--repeats`` after a warm-up frame:
JPEG decode, transform (coordinate channels, normalise, resize, pad), backbone (the ResNet),
FPN (with the coordinate channels of each level), the three subnets, postprocess (anchors,
decoding, NMS, back to original pixels), the crop classifier (crops + classification + box
head) and the offsets (the size prior fused with the GPS subnet's, ``ranging``). FLOPs are
counted by ``torch.utils.flop_counter.FlopCounterMode`` (convolutions and matrix products;
elementwise work is not counted). The dense part's FLOP/s is compared with the machine's
sgemm FLOP/s measured in the same process at the same thread count (a 2048^3 ``torch.matmul``).
``--runtimes openvino onnx ...`` also times each runtime's dense part on the same frames (the
best of the repeats, after a warm-up) and gives its FLOP/s against the same sgemm: the FLOPs are
torch's count of the network, which every runtime runs.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

PARTS = (
    "decode",
    "transform",
    "backbone",
    "fpn",
    "head_cls",
    "head_box",
    "head_gps",
    "postprocess",
    "classifier",
    "offsets",
)
DENSE = ("backbone", "fpn", "head_cls", "head_box", "head_gps")


def find_real(start: Path) -> Path | None:
    """``shared/data/gtsdb-train/images`` in ``start`` or a folder above it."""
    for folder in [start, *start.parents]:
        cand = folder / "shared" / "data" / "gtsdb-train" / "images"
        if cand.is_dir():
            return cand
    return None


def sgemm_flops(n: int = 2048, repeats: int = 5) -> float:
    """FLOP/s of a float32 ``n x n @ n x n`` matmul at torch's current thread count (best)."""
    import torch

    a, b = torch.rand(n, n), torch.rand(n, n)
    torch.matmul(a, b)
    best = min(_timed(lambda: torch.matmul(a, b))[1] for _ in range(repeats))
    return 2 * n**3 / best


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def _flops(fn) -> int:
    from torch.utils.flop_counter import FlopCounterMode

    with FlopCounterMode(display=False) as counter:
        fn()
    return int(counter.get_total_flops())


def profile_frame(model, path: str, threshold: float) -> dict:
    """``{part: (seconds, flops)}`` and ``boxes`` for one frame, each part run once."""
    import torch
    import torch.nn.functional as F

    from signhunter.detect import ranging
    from signhunter.detect.data import read_rgb
    from signhunter.detect.runtime import detector_of, postprocess, prepare
    from signhunter.detect.sign_detector import relabel

    det = detector_of(model)
    det.score_thresh = threshold
    fpn = det.backbone.fpn
    out: dict = {}

    def part(name, fn):
        res, sec = _timed(fn)
        out[name] = (sec, _flops(fn))
        return res

    img = part("decode", lambda: torch.from_numpy(read_rgb(path)).permute(2, 0, 1).float() / 255)
    image_list, original = part("transform", lambda: prepare(det, [img]))
    x = image_list.tensors
    body = part("backbone", lambda: fpn.body(x[:, :3]))

    def pyramid():
        feats = list(fpn.fpn(body).values())
        coords = [F.interpolate(x[:, 3:5], size=f.shape[-2:], mode="bilinear") for f in feats]
        return feats, coords

    feats, coords = part("fpn", pyramid)
    h = det.head
    head = {
        "cls_logits": part("head_cls", lambda: h.classification_head(feats)),
        "bbox_regression": part("head_box", lambda: h.regression_head(feats)),
        "gps_regression": part("head_gps", lambda: h.gps_head(feats, coords)),
    }
    dets = part("postprocess", lambda: postprocess(det, image_list, head, original))
    classifier = getattr(model, "classifier", None)
    if classifier is not None:
        dets = part("classifier", lambda: relabel([img], dets, classifier))
    rm = getattr(model, "range_model", None)
    d = dets[0]
    if rm is not None and len(d["boxes"]):
        names = [(classifier or det).config.classes[int(k)] for k in d["labels"].numpy().tolist()]
        off = d["offsets"].numpy()
        part(
            "offsets",
            lambda: ranging.apply_offsets(
                "fused", rm, d["boxes"].numpy(), names, img.shape[-1], img.shape[-2],
                off[:, 0], off[:, 1],
            ),
        )  # fmt: skip
    out["boxes"] = len(d["boxes"])
    return out


def best_of(fn, repeats: int):
    """``(seconds, result)``: the fastest of ``repeats`` calls of ``fn`` and its last result."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def runtime_dense_s(model, path, frames, threads, repeats, names) -> dict[str, float]:
    """Mean seconds a frame of each runtime's dense part (best of ``repeats`` per frame)."""
    import torch

    from signhunter.detect.data import read_rgb
    from signhunter.detect.runtime import detector_of, load_runtime, prepare

    det = detector_of(model)
    images = [torch.from_numpy(read_rgb(f)).permute(2, 0, 1).float() / 255 for f in frames]
    batches = [prepare(det, [img])[0].tensors for img in images]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            rt = load_runtime(name, det, path, threads, cache_dir=Path(tmp))
            rt.run(batches[0])  # warm-up (OpenVINO compiles for the shape)
            best = [best_of(lambda rt=rt, b=b: rt.run(b), repeats)[0] for b in batches]
            out[name] = sum(best) / len(best)
    return out


def run(frames: list[str], threads: int, repeats: int, threshold: float, runtimes=()) -> dict:
    import torch

    from signhunter.detect.weights import load_model

    torch.set_num_threads(threads)
    model, info = load_model()
    model.eval()
    with torch.inference_mode():
        profile_frame(model, frames[0], threshold)  # warm-up
        per = []
        for f in frames:
            runs = [profile_frame(model, f, threshold) for _ in range(repeats)]
            best = {p: min(r[p][0] for r in runs) for p in PARTS if p in runs[0]}
            per.append({p: (best[p], runs[0][p][1]) for p in best} | {"boxes": runs[0]["boxes"]})
        extra = runtime_dense_s(model, info.path, frames, threads, repeats, runtimes)
        gemm = sgemm_flops()
    n = len(per)
    mean = {p: sum(r.get(p, (0.0, 0))[0] for r in per) / n for p in PARTS}
    flops = {p: sum(r.get(p, (0.0, 0))[1] for r in per) / n for p in PARTS}
    dense_s = sum(mean[p] for p in DENSE)
    dense_f = sum(flops[p] for p in DENSE)
    return {
        "threads": threads,
        "frames": n,
        "boxes_per_frame": sum(r["boxes"] for r in per) / n,
        "seconds": mean,
        "flops": flops,
        "sgemm_flops_per_s": gemm,
        "dense_flops_per_s": dense_f / dense_s,
        "dense_share_of_sgemm": dense_f / dense_s / gemm,
        "runtimes": {
            k: {
                "dense_s": t,
                "dense_flops_per_s": dense_f / t,
                "share_of_sgemm": dense_f / t / gemm,
            }
            for k, t in extra.items()
        },
        "total_s": sum(mean.values()),
    }


def _synth_frames(folder: Path, n: int) -> list[str]:
    from signhunter.synth.config import SynthConfig
    from signhunter.synth.generate import generate

    generate(SynthConfig(segments=1, frames=n, seed=11, environment="town"), folder)
    return sorted(str(p) for p in folder.glob("*/JPEGImages/*.jpg"))


def table(results: dict[str, dict]) -> str:
    names = list(results)
    head = "| part | " + " | ".join(f"{k}: s/frame | share | GFLOP" for k in names) + " |"
    lines = [head, "|---|" + "---|---|---|" * len(names)]
    for p in PARTS:
        cells = []
        for r in results.values():
            s, f = r["seconds"][p], r["flops"][p]
            cells.append(f"{s:.4f} | {s / r['total_s']:.1%} | {f / 1e9:.1f}")
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    cells = [
        f"{r['total_s']:.3f} | 100% | {sum(r['flops'].values()) / 1e9:.1f}"
        for r in results.values()
    ]
    lines.append("| **frame** | " + " | ".join(cells) + " |")
    for k, r in results.items():
        lines.append(
            f"\n{k}: {r['frames']} frames, {r['boxes_per_frame']:.1f} boxes/frame at the cut, "
            f"{r['threads']} thread(s); dense part {r['dense_flops_per_s'] / 1e9:.1f} GFLOP/s = "
            f"{r['dense_share_of_sgemm']:.1%} of sgemm ({r['sgemm_flops_per_s'] / 1e9:.1f} GFLOP/s)"
        )
        for name, x in r.get("runtimes", {}).items():
            lines.append(
                f"{k}, --runtime {name}: dense part {x['dense_s']:.3f} s/frame, "
                f"{x['dense_flops_per_s'] / 1e9:.1f} GFLOP/s = {x['share_of_sgemm']:.1%} of sgemm"
            )
    return "\n".join(lines)


def cost_parser(doc: str) -> argparse.ArgumentParser:
    """The command line of the per-frame cost benchmarks (this one, detect_runtime): the
    docstring's first line, and --threads, --frames, --repeats and --threshold."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threshold", type=float, default=0.5, help="detect's default cut")
    return ap


def main() -> None:
    ap = cost_parser(__doc__)
    ap.add_argument("--real", type=Path, default=None)
    ap.add_argument("--real-frames", type=int, default=2)
    ap.add_argument("--runtimes", nargs="*", default=[], help="e.g. openvino onnx")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    real = a.real or find_real(Path(__file__).resolve().parent.parent)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        frames = _synth_frames(Path(tmp), a.frames)
        results["synthetic 1920x1080"] = run(frames, a.threads, a.repeats, a.threshold, a.runtimes)
    if real is not None and real.is_dir():
        photos = sorted(str(p) for p in real.glob("*.jpg"))[: a.real_frames]
        if photos:
            results["GTSDB 1360x800"] = run(photos, a.threads, a.repeats, a.threshold, a.runtimes)
    print(table(results))
    if a.json:
        a.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
