"""``signhunter train``: the group of training commands, one module per model."""

from __future__ import annotations

import importlib

import typer

# modules under signhunter.cli that define ``register_train(train_app)``
TRAIN_MODULES: tuple[str, ...] = (
    "train_detector",
    "train_similarity",
    "train_classifier",
    "train_range",
    "train_confidence",
    "train_label",
)


def register(app: typer.Typer) -> None:
    if not TRAIN_MODULES:
        return  # no trainer works yet: the group stays out of --help
    train_app = typer.Typer(
        help="Train the models (detector, crop classifier, size prior, similarity network, sign "
        "confidence, label confidence).",
        no_args_is_help=True,
    )
    for name in TRAIN_MODULES:
        importlib.import_module(f"signhunter.cli.{name}").register_train(train_app)
    app.add_typer(train_app, name="train")
