"""``signhunter train detector``: train GPS-RetinaNet on ARTS v2 or synthetic segments."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import (
    handle_errors,
    progress,
    read_detections_for,
    read_sources,
    set_torch_threads,
    stderr_console,
    training_command,
)
from signhunter.cli.options import (
    device_option,
    out_option,
    required_argument,
    threads_option,
    workers_option,
)
from signhunter.detect.config import DetectorConfig, TrainConfig

_M = DetectorConfig()
_T = TrainConfig()
PAPER_LR = 1e-4  # the paper's (Results: RetinaNet's defaults but lr 1e-4)
SHORT = {"classification": "cls", "bbox_regression": "box", "gps": "gps", "total": "total"}


def register_train(train_app: typer.Typer) -> None:
    train_app.command("detector")(train_detector_command)


def parse_crop(text: str) -> tuple[int, int] | None:
    """'384x384' -> (384, 384); 'full' -> None (whole frames)."""
    from signhunter.errors import ConfigError

    if text.strip().lower() == "full":
        return None
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(
            f"--crop {text!r}: expected WIDTHxHEIGHT (e.g. 384x384) or 'full'"
        ) from None
    return w, h


def parse_sizes(text: str) -> tuple[int, ...]:
    """'12,24,48' -> (12, 24, 48)."""
    from signhunter.errors import ConfigError

    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--anchor-sizes {text!r}: expected integers like 12,24,48") from None


@handle_errors
def train_detector_command(
    paths: list[Path] = required_argument(
        "Training data, one source each: ARTS v2 / synthetic segments (boxes and positions) "
        "or box-only sets of photographs (GTSDB gt.txt; the GPS term is masked for them)."
    ),
    weight: list[float] = typer.Option(
        [],
        "--weight",
        help="Mixing weight of each source, in the order of the paths (default 1 each): a view "
        "draws its source in proportion.",
    ),
    init: Path | None = typer.Option(
        None, "--init", help="Start from the weights of this model folder (same architecture)."
    ),
    unboxed: list[Path] = typer.Option(
        [],
        "--unboxed",
        help="Detections (a detections table) on the box-only training photographs: those "
        "scoring at least --unboxed-score that overlap no box are signs the set does not box, "
        "ignored by the loss instead of taught as background. May be added on resume.",
    ),
    unboxed_score: float = typer.Option(0.5, "--unboxed-score", help="Cut for --unboxed."),
    box_scale: str = typer.Option(
        "{:g}:{:g}".format(*_T.box_scale_range),
        "--box-scale",
        help="LOW:HIGH rescaling of box-only views (drawn log-uniformly).",
    ),
    block_frames: int = typer.Option(
        _T.block_frames, "--block-frames", help="Box-only sets are split in blocks of this many."
    ),
    out: Path = out_option("Model folder to write (and resume from)."),
    preset: str = typer.Option(
        "default",
        "--preset",
        help="default (small, CPU) or paper (ResNet-50 FPN v2, 256 ch, 9 anchors, 4 convs).",
    ),
    backbone: str | None = typer.Option(None, "--backbone", help="Override the preset's backbone."),
    fpn_channels: int | None = typer.Option(None, "--fpn-channels", help="FPN / subnet width."),
    head_convs: int | None = typer.Option(None, "--head-convs", help="Convs per subnet."),
    input_scale: float | None = typer.Option(
        None, "--input-scale", help="Fixed resize factor before the backbone."
    ),
    anchor_sizes: str | None = typer.Option(
        None, "--anchor-sizes", help="Base anchor size per level, e.g. 12,24,48,96,192."
    ),
    loss: str | None = typer.Option(None, "--loss", help="fle (paper) or fl (gamma 2)."),
    pretrained: str | None = typer.Option(
        None, "--pretrained", help="coco: start from torchvision's COCO weights."
    ),
    classes: str = typer.Option(
        "data",
        "--classes",
        help="data (the training labels), catalogue (every class of the synthetic sign "
        "catalogue, in its order) or agnostic (one class, 'sign': boxes for a crop classifier).",
    ),
    steps: int = typer.Option(_T.steps, "--steps", help="Optimizer steps."),
    batch_size: int = typer.Option(_T.batch_size, "--batch-size", help="Views a step."),
    lr: float | None = typer.Option(
        None, "--lr", help=f"Learning rate (default {_T.lr:g}; {PAPER_LR:g} with --preset paper)."
    ),
    crop: str = typer.Option(
        "x".join(map(str, _T.crop)),
        "--crop",
        help="Training views: WIDTHxHEIGHT crops at native scale, or full.",
    ),
    flip: bool = typer.Option(_T.flip, "--flip/--no-flip", help="Mirrored views (left_m negated)."),
    test_fraction: float = typer.Option(
        _T.test_fraction, "--test-fraction", help="Share of frames held out, by whole segments."
    ),
    eval_frames: int = typer.Option(_T.eval_frames, "--eval-frames", help="Test frames scored."),
    checkpoint_every: int = typer.Option(
        _T.checkpoint_every, "--checkpoint-every", help="Steps between checkpoints."
    ),
    workers: int = workers_option(_T.num_workers),
    device: str = device_option(_T.device),
    threads: int = threads_option(_T.threads),
    seed: int = typer.Option(_T.seed, "--seed", help="Seed of the split, views and weights."),
    resume: bool = typer.Option(
        True, "--resume/--no-resume", help="Continue from OUT/checkpoint when it is there."
    ),
) -> None:
    """Train the detector; the split is by segment, so no sign is in training and test."""
    params = dict(locals())  # every option as given: recorded as the exact command
    from signhunter.detect.config import preset as get_preset
    from signhunter.detect.train import train_detector

    console = stderr_console()
    overrides = {
        k: v
        for k, v in dict(
            backbone=backbone,
            fpn_channels=fpn_channels,
            head_convs=head_convs,
            input_scale=input_scale,
            loss=loss,
            pretrained=pretrained,
        ).items()
        if v is not None
    }
    if anchor_sizes is not None:
        overrides["anchor_sizes"] = parse_sizes(anchor_sizes)
    if classes == "catalogue":
        from signhunter.synth.catalogue import class_codes

        overrides["classes"] = tuple(class_codes())
    elif classes == "agnostic":
        from signhunter.detect.config import AGNOSTIC

        overrides["classes"] = AGNOSTIC
    elif classes != "data":
        from signhunter.errors import unknown_name

        raise unknown_name("class list", classes, ("data", "catalogue", "agnostic"))
    mc = get_preset(preset, **overrides)
    try:
        lo, hi = (float(v) for v in box_scale.split(":"))
    except ValueError:
        from signhunter.errors import ConfigError

        raise ConfigError(f"--box-scale {box_scale!r}: expected LOW:HIGH, e.g. 0.6:1.6") from None
    tc = TrainConfig(
        box_scale_range=(lo, hi),
        block_frames=block_frames,
        init=None if init is None else str(init),
        steps=steps,
        batch_size=batch_size,
        lr=lr if lr is not None else (PAPER_LR if preset == "paper" else _T.lr),
        crop=parse_crop(crop),
        flip=flip,
        test_fraction=test_fraction,
        eval_frames=eval_frames,
        checkpoint_every=checkpoint_every,
        num_workers=workers,
        device=device,
        threads=threads,
        seed=seed,
    ).validate()
    set_torch_threads(threads)
    import torch

    if device.startswith("cuda") and not torch.cuda.is_available():
        from signhunter.errors import ConfigError

        raise ConfigError("--device cuda: no CUDA GPU is visible to torch here")
    from signhunter.detect.split import unboxed_regions

    survey, sources = read_sources(paths, weight)
    ignore = None
    if unboxed:
        dets = read_detections_for(unboxed, survey)
        ignore = unboxed_regions(dets, survey.annotations, survey.frames, unboxed_score)
        console.print(
            f"{len(ignore)} unboxed signs ignored by the loss (from {len(dets)} detections)"
        )
    with progress(console) as bar:
        task = bar.add_task("training", total=tc.steps, info="")

        def advance(step, total, losses):
            info = " ".join(f"{SHORT.get(k, k)} {v:.3f}" for k, v in losses.items())
            bar.update(task, completed=step, info=info)

        result = train_detector(
            survey.frames,
            survey.annotations,
            survey.roots,
            out,
            mc,
            tc,
            resume=resume,
            command=training_command("detector", paths, params),
            on_step=advance,
            sources=sources,
            unboxed=ignore,
        )
    console.print(
        f"trained {result.steps} steps"
        + (f" (resumed at {result.resumed_from})" if result.resumed_from else "")
        + f" in {result.seconds:.0f} s on {len(result.train_segments)} segments; "
        + f"losses {', '.join(f'{k} {v:.3f}' for k, v in result.losses.items())}"
    )
    if result.metrics is not None:
        g = result.metrics["gps_error"]
        med = "-" if g["median_m"] is None else f"{g['median_m']:.2f} m"
        console.print(
            f"test ({len(result.test_segments)} segments): mAP@0.5 "
            f"{result.metrics['map50']:.3f}, median GPS error {med} over {g['n']} "
            "true detections"
        )
    if result.skipped_views:
        console.print(f"[yellow]{result.skipped_views} views skipped[/] (unreadable images)")
    console.print(f"model -> {result.out_dir}")
