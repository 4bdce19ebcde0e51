"""``signhunter train classifier``: the crop classifier of a class-agnostic detector."""

from __future__ import annotations

import json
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
from signhunter.cli.options import out_option, required_argument, threads_option
from signhunter.detect.config import ClassifierConfig, ClassifierTrainConfig

_C = ClassifierConfig()
_T = ClassifierTrainConfig()
WORST_LISTED = 5


def register_train(train_app: typer.Typer) -> None:
    train_app.command("classifier")(train_classifier_command)


def detector_split(out: Path) -> dict:
    """The split settings of the detector already in ``out`` (seed, test_fraction,
    split_radius_m, test_segments), {} when there is none yet; a detector that names its own
    classes is refused (its labels would never be the classifier's)."""
    from signhunter.detect.config import AGNOSTIC
    from signhunter.detect.weights import CONFIG_FILE, read_info
    from signhunter.errors import ConfigError

    if not (out / CONFIG_FILE).is_file():
        return {}
    info = read_info(out)
    if tuple(info.config.classes) != AGNOSTIC:
        raise ConfigError(
            f"holds a detector with {len(info.config.classes)} classes of its own; a crop "
            "classifier goes with a class-agnostic one (train detector --classes agnostic)",
            out,
        )
    tc = info.provenance.get("train_config") or {}
    keys = ("seed", "test_fraction", "split_radius_m", "block_frames")
    split = {k: tc[k] for k in keys if k in tc}
    if "test_segments" in info.provenance:
        split["test_segments"] = list(info.provenance["test_segments"])
    return split


@handle_errors
def train_classifier_command(
    paths: list[Path] = required_argument(
        "Training segments (ARTS v2 / synthetic): the detector's."
    ),
    out: Path = out_option("The class-agnostic detector's model folder (the classifier goes in)."),
    epochs: int = typer.Option(_T.epochs, "--epochs", help="Passes over the training crops."),
    crop_px: int = typer.Option(_C.crop_px, "--crop-px", help="Crop side the classifier sees."),
    batch_size: int = typer.Option(_T.batch_size, "--batch-size", help="Crops a step."),
    lr: float = typer.Option(_T.lr, "--lr", help="AdamW learning rate."),
    seed: int | None = typer.Option(
        None, "--seed", help="Split / draw seed (default: the detector's in OUT, else 0)."
    ),
    test_fraction: float | None = typer.Option(
        None,
        "--test-fraction",
        help=f"Held-out share of frames (default: the detector's in OUT, else {_T.test_fraction}).",
    ),
    renders_per_class: int = typer.Option(
        _T.renders_per_class,
        "--renders-per-class",
        help="Also train on this many rendered catalogue faces a class (on background patches of "
        "the training frames); the class list then holds every catalogue class.",
    ),
    background: bool = typer.Option(
        _T.background,
        "--background/--no-background",
        help="Learn a 'not a sign' class that vetoes the detector's false positives.",
    ),
    refine_boxes: bool = typer.Option(
        _T.refine_boxes,
        "--refine-boxes/--no-refine-boxes",
        help="Train the box head that refines the detector's boxes from the crop.",
    ),
    negatives: list[Path] = typer.Option(
        [],
        "--negatives",
        help="Detections of (some of) these segments by the detector in OUT (repeatable): the "
        "ones that overlap no annotation are hard negatives of the background class (those of "
        "held-out segments measure how many it vetoes).",
    ),
    distractors_per_kind: int = typer.Option(
        _T.distractors_per_kind,
        "--distractors-per-kind",
        help="Rendered look-alikes (billboards, plates, ...) of each kind for the background.",
    ),
    threads: int = threads_option(1),
) -> None:
    """Train the crop classifier on the training segments' annotated boxes (the detector's
    split) and write classifier.safetensors + classifier.json into OUT."""
    params = dict(locals())
    from rich.markup import escape

    from signhunter.detect.train_classifier import train_classifier
    from signhunter.synth.renderers import catalogue_renderers

    console = stderr_console()
    split = detector_split(out)
    tc = ClassifierTrainConfig(
        epochs=epochs,
        batch_size=batch_size,
        lr=lr,
        seed=seed if seed is not None else split.get("seed", _T.seed),
        test_fraction=test_fraction
        if test_fraction is not None
        else split.get("test_fraction", _T.test_fraction),
        split_radius_m=split.get("split_radius_m", _T.split_radius_m),
        block_frames=split.get("block_frames", _T.block_frames),
        renders_per_class=renders_per_class,
        background=background,
        refine_boxes=refine_boxes,
        distractors_per_kind=distractors_per_kind,
        threads=threads,
    ).validate()
    cfg = ClassifierConfig(crop_px=crop_px).validate()
    set_torch_threads(threads)
    survey, sources = read_sources(paths)
    mined = None
    if negatives:
        mined = read_detections_for(negatives, survey)
    with progress(console) as bar:
        tasks = {
            "crops": bar.add_task("cropping", total=None, info=""),
            "train": bar.add_task("training", total=None, info="", start=False),
        }

        def advance(phase, done, total, info):
            task = tasks[phase]
            if phase == "train" and done == 1:
                bar.start_task(task)
            text = f"epoch {info['epoch']} loss {info['loss']:.3f}" if info else ""
            bar.update(task, completed=done, total=total, info=text)

        result = train_classifier(
            survey.frames,
            survey.annotations,
            survey.roots,
            out,
            cfg,
            tc,
            on_step=advance,
            command=training_command("classifier", paths, params),
            negatives=mined,
            sources=sources,
            renderers=catalogue_renderers(),
        )
    acc = "-" if result.accuracy is None else f"{result.accuracy:.3f}"
    console.print(
        f"trained {result.epochs} epochs in {result.seconds:.0f} s on {result.n_train} crops "
        + (f"+ {result.n_rendered} rendered " if result.n_rendered else "")
        + f"({len(result.classes)} classes, {len(result.train_segments)} segments); train top-1 "
        f"{result.train_accuracy:.3f}"
    )
    console.print(
        f"test ({len(result.test_segments)} segments, {result.n_test} crops"
        + (f", {result.n_test_unseen} of classes never trained on" if result.n_test_unseen else "")
        + f"): top-1 accuracy {acc}"
        + (
            f" ({result.known_accuracy:.3f} on the classes trained on)"
            if result.n_test_unseen and result.known_accuracy is not None
            else ""
        )
    )
    if result.n_negatives:
        n = result.n_negatives
        console.print(
            f"background: {n['patches']} patches, {n['look-alikes']} look-alikes, "
            f"{n['mined']} mined false positives; held out: "
            + (
                f"{result.sign_retention:.3f} of the signs kept"
                if result.sign_retention is not None
                else "no signs"
            )
            + (
                f", {result.background_rejection:.3f} of the false positives vetoed"
                if result.background_rejection is not None
                else ""
            )
        )
    known = [kv for kv in result.per_class.items() if kv[1]["known"]]
    worst = sorted(known, key=lambda kv: (kv[1]["accuracy"], -kv[1]["n"]))
    if worst:
        listed = ", ".join(
            f"{k} {v['correct']}/{v['n']}" for k, v in worst[:WORST_LISTED] if v["accuracy"] < 1
        )
        if listed:
            console.print(f"  hardest test classes: {escape(listed)}")
    if "test_segments" in split and split["test_segments"] != result.test_segments:
        console.print(
            "[yellow]warning:[/] the held-out segments differ from the detector's "
            f"({json.dumps(split['test_segments'])}): other data or split settings"
        )
    if result.skipped_frames:
        console.print(f"[yellow]{len(result.skipped_frames)} frames skipped[/] (unreadable)")
    console.print(f"classifier -> {result.out_dir}")
