"""Training GPS-RetinaNet: split by segment, draw views, AdamW, checkpoints and resume.

Input contract: ``frames`` / ``annotations`` are FRAMES / ANNOTATIONS tables of ARTS v2 or
synthetic segments; ``roots`` maps each segment to its folder.

The split is by segment and geographic (:mod:`.split`), so one physical sign never sits on
both sides. Checkpoints (weights, optimizer moments, step) go to ``OUT/checkpoint/`` every
``checkpoint_every`` steps as safetensors + JSON; a run started again with the same settings
continues from the last one and, since every view is drawn from ``(seed, step, k)``, sees the
same views as an uninterrupted run. The final model is ``OUT/model.safetensors`` +
``OUT/config.json`` (with the command and the test figures) and ``OUT/metrics.json``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.detect.config import AGNOSTIC, DetectConfig, DetectorConfig, TrainConfig
from signhunter.detect.split import split_training
from signhunter.errors import ConfigError, InputError
from signhunter.io.boxsets import ignored
from signhunter.tables import atomic_write, atomic_write_text

CHECKPOINT = "checkpoint"


@dataclass
class TrainResult:
    out_dir: Path
    steps: int
    resumed_from: int
    train_segments: list[str]
    test_segments: list[str]
    losses: dict[str, float]
    metrics: dict | None
    skipped_views: int
    seconds: float


def _lr(step: int, tc: TrainConfig) -> float:
    if step < tc.warmup_steps:
        return tc.lr * (step + 1) / tc.warmup_steps
    t = (step - tc.warmup_steps) / max(1, tc.steps - tc.warmup_steps)
    return tc.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(1.0, t))))


def _fingerprint(mc: DetectorConfig, tc: TrainConfig, segments: list[str], mix=None) -> dict:
    t = dataclasses.asdict(tc) | ({"mix": mix} if mix else {})
    for k in ("checkpoint_every", "num_workers", "device", "threads", "eval_frames"):
        t.pop(k)  # how a run is executed, not what it computes
    t.pop("steps")  # more steps may be asked for on resume
    return {"model": mc.to_dict(), "train": t, "segments": segments}


def _save_checkpoint(ckpt: Path, model, optimizer, step: int, fingerprint: dict, losses) -> None:
    from safetensors.torch import save

    from signhunter.detect.weights import save_model

    save_model(model, ckpt)
    state = optimizer.state_dict()
    tensors = {}
    for pid, st in state["state"].items():
        for name, value in st.items():
            tensors[f"{pid}.{name}"] = value.detach().cpu().contiguous()
    atomic_write(ckpt / "optimizer.safetensors", lambda f: f.write(save(tensors)))
    doc = {
        "step": step,
        "fingerprint": fingerprint,
        "param_groups": state["param_groups"],
        "losses": losses,
    }
    atomic_write_text(ckpt / "state.json", json.dumps(doc, indent=1, sort_keys=True) + "\n")


def _load_checkpoint(ckpt: Path, model, optimizer, fingerprint: dict) -> tuple[int, dict]:
    from safetensors.torch import load_file

    from signhunter.detect.weights import load_detector

    state_path = ckpt / "state.json"
    if not state_path.is_file():
        return 0, {}
    doc = json.loads(state_path.read_text())
    if doc.get("fingerprint") != json.loads(json.dumps(fingerprint)):
        raise ConfigError(
            "holds a checkpoint of another training run (other data or settings): "
            "use another --out folder or --no-resume",
            ckpt,
        )
    saved, _ = load_detector(ckpt)  # an agnostic checkpoint has none
    model.load_state_dict(saved.state_dict())
    tensors = load_file(str(ckpt / "optimizer.safetensors"))
    st: dict = {}
    for key, value in tensors.items():
        pid, name = key.split(".", 1)
        st.setdefault(int(pid), {})[name] = value
    optimizer.load_state_dict({"state": st, "param_groups": doc["param_groups"]})
    return int(doc["step"]), dict(doc.get("losses") or {})


def train_detector(
    frames: pd.DataFrame,
    annotations: pd.DataFrame,
    roots: dict[str, Path],
    out_dir: Path,
    model_config: DetectorConfig = DetectorConfig(),
    train_config: TrainConfig = TrainConfig(),
    resume: bool = True,
    command: str = "",
    on_step: Callable[[int, int, dict], None] | None = None,
    sources: list[tuple[str, list[str], float]] | None = None,
    unboxed: pd.DataFrame | None = None,
) -> TrainResult:
    """Train, checkpoint, evaluate on the held-out segments and save to ``out_dir``.

    ``model_config.classes`` empty: the class list is the training data's sorted labels.
    ``on_step(step, total, losses)`` is called after every step (the progress bar).
    ``sources``: each data source's name, segments and mixing weight (default: one source);
    each source is split on its own, so each gives ``test_fraction`` of its frames to test.
    Box-only segments are cut into blocks first (:func:`cut_blocks`). ``unboxed``: ignore-box
    rows (:func:`unboxed_regions`) added to the training frames; they may be added on resume.
    """
    import torch
    from torch.utils.data import DataLoader

    from signhunter.detect.builders import build_model
    from signhunter.detect.data import TrainViews, build_samples, collate
    from signhunter.detect.weights import save_model

    tc = train_config.validate()
    t0 = time.perf_counter()
    if tuple(model_config.classes) == AGNOSTIC:
        # class-agnostic boxes: every sign is one class; its label comes from the classifier
        annotations = annotations.assign(label=AGNOSTIC[0])
    if len(frames) == 0:
        raise InputError("no frames to train on")
    if unboxed is not None and len(unboxed):
        annotations = pd.concat([annotations, unboxed], ignore_index=True)
    split = split_training(frames, annotations, roots, sources, tc)
    frames, annotations, roots = split.frames, split.annotations, split.roots
    train_segs, test_segs = split.train_segments, split.test_segments
    train_frames = frames[frames["segment"].isin(train_segs)].reset_index(drop=True)
    train_ann = annotations[annotations["segment"].isin(train_segs)]
    annotations = annotations[~ignored(annotations)]  # the figures are on the truth alone
    real = ~ignored(train_ann)
    classes = tuple(model_config.classes) or tuple(sorted(train_ann.loc[real, "label"].unique()))
    if not classes:
        raise InputError("the training segments hold no annotated sign")
    mc = dataclasses.replace(model_config, classes=classes).validate()
    samples, dropped = build_samples(train_frames, train_ann, roots, classes, mc.target_transform)

    torch.manual_seed(tc.seed)
    model = build_model(mc)
    if tc.init:
        _init_from(model, Path(tc.init))
    device = torch.device(tc.device)
    model.to(device)
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(params, lr=tc.lr, weight_decay=tc.weight_decay)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ckpt = out_dir / CHECKPOINT
    mix = None
    if sources is not None and len(sources) > 1:
        mix = [[list(segs), float(w)] for _, segs, w in sources]
    fingerprint = _fingerprint(mc, tc, train_segs, mix)
    start, ema = _load_checkpoint(ckpt, model, optimizer, fingerprint) if resume else (0, {})
    model.to(device)

    views = TrainViews(
        samples,
        tc.steps,
        tc.batch_size,
        tc.crop,
        tc.positive_fraction,
        tc.flip,
        tc.colour_jitter,
        tc.seed,
        sources=[
            (np.flatnonzero(train_frames["segment"].isin(tr).to_numpy()), w)
            for tr, w in zip(split.train, split.weights, strict=True)
        ],
        scale_range=tc.box_scale_range,
    )
    batches = [
        list(range(s * tc.batch_size, (s + 1) * tc.batch_size)) for s in range(start, tc.steps)
    ]
    loader = DataLoader(
        views, batch_sampler=batches, num_workers=tc.num_workers, collate_fn=collate
    )
    model.train()
    skipped = 0
    step = start
    for step, (images, targets, skip) in enumerate(loader, start=start):
        skipped += len(skip)
        if not images:
            continue
        for g in optimizer.param_groups:
            g["lr"] = _lr(step, tc)
        images = [im.to(device) for im in images]
        targets = [{k: v.to(device) for k, v in t.items()} for t in targets]
        losses = model(images, targets)
        total = sum(losses.values())
        if not torch.isfinite(total):
            raise ConfigError(f"the loss became {float(total)} at step {step}: lower --lr")
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        torch.nn.utils.clip_grad_norm_(params, tc.max_grad_norm)
        optimizer.step()
        parts = {k: float(v.detach()) for k, v in losses.items()} | {"total": float(total.detach())}
        for k, v in parts.items():  # smoothed for the progress bar and the record
            ema[k] = v if k not in ema else 0.9 * ema[k] + 0.1 * v
        if (step + 1) % tc.checkpoint_every == 0 and step + 1 < tc.steps:
            _save_checkpoint(ckpt, model, optimizer, step + 1, fingerprint, ema)
        if on_step is not None:
            on_step(step + 1, tc.steps, dict(ema))
    _save_checkpoint(ckpt, model, optimizer, tc.steps, fingerprint, ema)

    metrics = None
    model.eval()
    if test_segs:
        metrics = evaluate_on(model, frames, annotations, roots, test_segs, tc)
        if len(split.names) > 1:  # each source's own figures (a box-only one has no GPS error)
            metrics["sources"] = {}
            for name, te in zip(split.names, split.test, strict=True):
                if te:
                    m = evaluate_on(model, frames, annotations, roots, te, tc)
                    metrics["sources"][name] = {
                        "map50": m["map50"],
                        "gps_error": m["gps_error"],
                        "segments": te,
                    }
    seconds = time.perf_counter() - t0
    provenance = {
        "command": command,
        "train_config": dataclasses.asdict(tc),
        "train_segments": train_segs,
        "test_segments": test_segs,
        "final_losses": ema,
        "dropped_annotations": dropped,
        "test_figures": None
        if metrics is None
        else {"map50": metrics["map50"], "gps_error": metrics["gps_error"]},
        "seconds": seconds,
    }
    save_model(model.cpu(), out_dir, provenance, half=True)
    atomic_write_text(
        out_dir / "metrics.json",
        json.dumps({"test": metrics, "provenance": provenance}, indent=2) + "\n",
    )
    return TrainResult(
        out_dir, tc.steps, start, train_segs, test_segs, ema, metrics, skipped, seconds
    )


def _init_from(model, folder: Path) -> None:
    """Start from the weights of the model in ``folder`` (same architecture: every tensor's name
    and shape must fit; the class list may differ only when both are class-agnostic)."""
    from signhunter.detect.weights import load_detector

    saved, _ = load_detector(folder)
    mine, theirs = model.state_dict(), saved.state_dict()
    bad = [k for k in mine if k not in theirs or theirs[k].shape != mine[k].shape]
    if bad or set(theirs) - set(mine):
        raise ConfigError(
            f"--init: the model there does not fit this architecture ({len(bad)} tensors "
            f"differ, first {bad[:1]}): give the same --preset and options",
            folder,
        )
    model.load_state_dict(theirs)


def evaluate_on(model, frames, annotations, roots, segments, tc: TrainConfig) -> dict:
    """mAP@0.5 and GPS error on (up to ``tc.eval_frames`` evenly spaced) frames of ``segments``."""
    from signhunter.detect.evaluation import evaluate_detections
    from signhunter.detect.stage import detect

    f = frames[frames["segment"].isin(segments)].reset_index(drop=True)
    if len(f) > tc.eval_frames:
        f = f.iloc[np.linspace(0, len(f) - 1, tc.eval_frames).round().astype(int)]
    # a low threshold for mAP: the precision-recall curve needs the low-scoring detections
    cfg = DetectConfig(
        score_threshold=0.05, batch_size=1, num_workers=tc.num_workers, device=tc.device
    )
    res = detect(f, roots, model, cfg)
    keys = set(zip(f["segment"], f["image"], strict=False))
    ann = annotations[
        [k in keys for k in zip(annotations["segment"], annotations["image"], strict=False)]
    ]
    return evaluate_detections(res.table, ann, f)
