"""The crop classifier's cost beside the detector's, in one process (random weights: the cost
does not depend on them).

    .venv/bin/python -m benchmarks.bench_classifier [--threads 1] [--crops 256] [--repeats 3]

Times, on the same threads: the default classifier (100 classes + the background, box head) on
a batch of 40 px crops; the same without the box head (what the head adds); and one forward
pass of the default detector on a 1920x1080 frame. Reports crops/s and the classifier's cost of
a frame's worth of crops (``--per-frame``, 20 by default: about what a 0.05 threshold keeps)
as a share of the detector's frame. The best of ``--repeats`` runs of each counts.
"""

from __future__ import annotations

import argparse
import json
import time


def _best(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--crops", type=int, default=256)
    ap.add_argument("--per-frame", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    import torch

    from signhunter.detect.builders import build_model
    from signhunter.detect.classifier import BACKGROUND, CropClassifier, classify_and_refine
    from signhunter.detect.config import AGNOSTIC, ClassifierConfig, preset
    from signhunter.synth.catalogue import class_codes

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    classes = (*sorted(class_codes()), BACKGROUND)
    crops = torch.rand(args.crops, 3, 40, 40)
    out = {"threads": args.threads, "crops": args.crops}
    for name, head in (("classifier_box_head", True), ("classifier_plain", False)):
        model = CropClassifier(ClassifierConfig(classes=classes, box_head=head)).eval()
        s = _best(lambda m=model: classify_and_refine(m, crops), args.repeats)
        out[f"{name}_crops_per_s"] = args.crops / s
    detector = build_model(preset("default", classes=AGNOSTIC)).eval()
    frame = torch.rand(3, 1080, 1920)
    with torch.inference_mode():
        out["detector_s_per_frame"] = _best(lambda: detector([frame]), args.repeats)
    per_frame = args.per_frame / out["classifier_box_head_crops_per_s"]
    out["classifier_share_of_detector_frame"] = per_frame / out["detector_s_per_frame"]
    out["box_head_cost_ratio"] = (
        out["classifier_plain_crops_per_s"] / out["classifier_box_head_crops_per_s"]
    )
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
