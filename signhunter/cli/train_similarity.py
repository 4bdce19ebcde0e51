"""``signhunter train similarity``: train the similarity network on annotated segments."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, progress, stderr_console
from signhunter.cli.options import out_option, required_argument, threads_option
from signhunter.track.config import SimilarityTrainConfig

_D = SimilarityTrainConfig()


def register_train(train_app: typer.Typer) -> None:
    @train_app.command("similarity")
    @handle_errors
    def train_similarity_command(
        paths: list[Path] = required_argument("Annotated segments (ARTS v2 / synthetic)."),
        out: Path = out_option("Model folder to write."),
        detector: Path | None = typer.Option(
            None,
            "--detector",
            help="Detector model folder: its noise is measured on these segments (IoU > 0.9 rule).",
        ),
        detections: Path | None = typer.Option(
            None,
            "--detections",
            help="A detections table of these segments to measure the noise from.",
        ),
        noise_file: Path | None = typer.Option(None, "--noise", help="A noise model JSON to use."),
        persistent_noise: float = typer.Option(
            _D.persistent_noise,
            "--persistent-noise",
            help="Share of the position error's variance a sign keeps across its frames (0: "
            "independent per detection, the paper's sampling).",
        ),
        noise_iou: float = typer.Option(
            0.9,
            "--noise-iou",
            help="An annotation's noise record needs exactly one detection over this IoU (the "
            "paper's 0.9 keeps only the best boxes; lower it when that leaves few records).",
        ),
        epochs: int = typer.Option(_D.epochs, "--epochs"),
        lr: float = typer.Option(_D.lr, "--lr"),
        batch_size: int = typer.Option(_D.batch_size, "--batch-size"),
        copies: int = typer.Option(
            _D.copies, "--copies", help="Corrupted copies of the annotations."
        ),
        max_gap: int = typer.Option(
            _D.max_gap, "--max-gap", help="Pairs up to max_gap+1 frames apart."
        ),
        seed: int = typer.Option(_D.seed, "--seed"),
        threads: int = threads_option(_D.num_threads),
    ):
        """Train the similarity network (BCE, Adam 0.01, 20 epochs, 80/10/10 split by segment)."""
        from signhunter.errors import ConfigError, InputError
        from signhunter.io.images import read_image
        from signhunter.io.segments import read_survey
        from signhunter.track.noise import NoiseModel, default_noise, measure_noise
        from signhunter.track.train import train_similarity
        from signhunter.track.weights import save_similarity

        console = stderr_console()
        if not 0.0 < noise_iou < 1.0:
            raise ConfigError(f"--noise-iou {noise_iou}: expected 0 < IoU < 1")
        if sum(x is not None for x in (detector, detections, noise_file)) > 1:
            raise ConfigError("give at most one of --detector, --detections, --noise")
        config = SimilarityTrainConfig(
            epochs=epochs,
            lr=lr,
            batch_size=batch_size,
            copies=copies,
            max_gap=max_gap,
            seed=seed,
            persistent_noise=persistent_noise,
            num_threads=threads,
        )
        survey = read_survey(paths)
        ann = survey.annotations
        if len(ann) == 0:
            raise InputError(
                "no annotations in these segments: the network trains on annotations", paths[0]
            )
        if noise_file is not None:
            noise = NoiseModel.load(noise_file)
        elif detections is not None:
            from signhunter.tables import read_table

            noise = measure_noise(ann, read_table(detections, "detections"), noise_iou)
        elif detector is not None:
            from signhunter.detect.stage import detect
            from signhunter.detect.weights import load_model

            model, _ = load_model(detector)
            with progress(console, transient=True) as bar:
                task = bar.add_task("detect", total=len(survey.frames), info="")
                result = detect(
                    survey.frames,
                    survey.roots,
                    model,
                    progress=lambda d, t, info="": bar.update(task, completed=d),
                )
            noise = measure_noise(ann, result.table, noise_iou)
        else:
            noise = default_noise()
        s = noise.summary()
        console.print(
            f"noise: {s['source']}, {s['n_matched']} records, class agreement "
            f"{s['class_agreement']:.3f}"
        )
        roots = survey.roots

        def load(segment, image):
            return read_image(Path(roots[segment]) / image)

        with progress(console) as bar:
            tasks = {}

            def report(stage, done, total, info):
                if stage not in tasks:
                    tasks[stage] = bar.add_task(stage, total=total, info="")
                bar.update(tasks[stage], completed=done, info=info)

            result = train_similarity(ann, load, noise, config, progress=report)
        extra = {
            "command": "signhunter train similarity "
            + " ".join(shlex.quote(a) for a in sys.argv[3:]),
            "noise": s,
            "percentiles": {str(k): v for k, v in result.percentiles.items()},
            "test": result.test_metrics,
            "counts": result.counts,
            "history": result.history,
            "seed": seed,
        }
        save_similarity(out, result.net, provenance=extra)
        noise.save(Path(out) / "noise.json")
        console.print(f"pairs: {json.dumps(result.counts)}")
        table = "  ".join(f"{k}%: {v:.4f}" for k, v in result.percentiles.items())
        console.print(f"test error percentiles: {table}")
        if result.skipped_images:
            console.print(
                f"[yellow]{len(result.skipped_images)} image(s) unreadable (zero crops); "
                f"first: {result.skipped_images[0]}[/]"
            )
        console.print(f"model -> {out}")
