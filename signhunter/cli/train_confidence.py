"""``signhunter train confidence``: the sign-confidence model condense filters with."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, stderr_console, training_command
from signhunter.cli.options import out_option
from signhunter.cli.train_options import (
    annotated_tracks_argument,
    check_fit_options,
    match_radius_option,
    truth_folders_option,
    truth_of,
)
from signhunter.condense.config import CondenseConfig

_D = CondenseConfig()


def register_train(train_app: typer.Typer) -> None:
    train_app.command("confidence")(train_confidence_command)


@handle_errors
def train_confidence_command(
    paths: list[Path] = annotated_tracks_argument(),
    out: Path = out_option("Where to write the model (JSON)."),
    truth: list[Path] = truth_folders_option(),
    radius: float = match_radius_option("A sign within this many metres of a truth sign is true."),
    model: str = typer.Option(
        "logistic",
        "--model",
        help="The kind of model: logistic (one weight per cue; fits any set of signs) or boosted "
        "(small trees over the cues together, the shipped kind; needs a few hundred signs at the "
        "default --min-leaf; docs/condense.md).",
    ),
    l2: float = typer.Option(
        1.0,
        "--l2",
        help="Ridge penalty: on the standardised weights (logistic), on the leaf values (boosted).",
    ),
    trees: int | None = typer.Option(
        None, "--trees", help="--model boosted: boosting rounds (default 300)."
    ),
    learning_rate: float | None = typer.Option(
        None, "--learning-rate", help="--model boosted: the shrinkage of each tree (default 0.02)."
    ),
    max_leaves: int | None = typer.Option(
        None, "--max-leaves", help="--model boosted: leaves per tree (default 8)."
    ),
    min_leaf: int | None = typer.Option(
        None, "--min-leaf", help="--model boosted: the fewest signs in a leaf (default 30)."
    ),
    features: str | None = typer.Option(
        None,
        "--features",
        help="The cues to weigh, comma-separated (docs/condense.md); default: every cue.",
    ),
    method: str = typer.Option(_D.method, "--method", help="The condensing method."),
    stitch_radius: float = typer.Option(
        _D.stitch_radius_m, "--stitch-radius", help="As `condense --stitch-radius`."
    ),
) -> None:
    """Fit the model of a sign's confidence (docs/condense.md), logistic or boosted trees, to
    the signs condensed from annotated tracks, each labelled by a strongest-first matching to
    the truth, and choose the threshold of best F1 over them (for trees, the middle of the best
    F1's plateau over predictions made out of sample)."""
    params = dict(locals())
    from dataclasses import replace

    from rich.markup import escape

    from signhunter.condense.confidence import FEATURES, MODEL_TYPES, save_confidence
    from signhunter.condense.confidence_fit import (
        labelled_signs,
        train_confidence,
        training_figures,
    )
    from signhunter.errors import ConfigError, InputError
    from signhunter.tables import read_table

    check_fit_options(radius, l2, truth, paths)
    if model not in MODEL_TYPES:
        raise ConfigError(f"--model: unknown {model!r}: expected one of {', '.join(MODEL_TYPES)}")
    boosting = boosting_params(model, l2, trees, learning_rate, max_leaves, min_leaf)
    names = list(FEATURES) if features is None else [f.strip() for f in features.split(",")]
    if not all(names):
        raise ConfigError(f"--features: an empty cue name in {features!r}")
    unknown = [f for f in names if f not in FEATURES]
    if unknown:
        raise ConfigError(
            f"--features: unknown cue {unknown[0]!r}: expected one of {', '.join(FEATURES)}"
        )
    if len(set(names)) != len(names):
        raise ConfigError(f"--features names a cue twice: {features}")
    params["features"] = ",".join(names)  # the command recorded names what was weighed
    config = replace(_D, method=method, stitch_radius_m=stitch_radius)
    console = stderr_console()
    sets = []
    for i, path in enumerate(paths):
        tracks = read_table(path, "tracks")
        annotations, segments = truth_of(tracks, path, truth[i] if truth else None)
        labelled = labelled_signs(tracks, annotations, config, radius, segments, str(path))
        console.print(
            f"{escape(str(path))}: {len(labelled.is_true)} signs, {labelled.n_true} true, "
            f"{labelled.n_truth} truth signs"
        )
        sets.append(labelled)
    try:
        provenance = {"command": training_command("confidence", paths, params)}
        fitted = train_confidence(
            sets, l2=l2, names=names, provenance=provenance, model_type=model, boosting=boosting
        )
    except ValueError as err:
        raise InputError(str(err), ", ".join(map(str, paths))) from None
    figures = training_figures(sets, fitted)
    fitted.provenance.update({**figures, "radius_m": radius})
    where = save_confidence(fitted, out)
    console.print(
        f"{model} confidence model from {figures['signs']} signs ({figures['true_signs']} true, "
        f"{figures['truth_signs']} truth signs): threshold {fitted.threshold:.3f}, F1 over these "
        f"signs {figures['f1_all_signs']:.3f} -> {figures['f1_at_threshold']:.3f} -> "
        f"{escape(str(where))}"
    )


def boosted_options_given(trees, learning_rate, max_leaves, min_leaf) -> list[str]:
    names = ("--trees", "--learning-rate", "--max-leaves", "--min-leaf")
    values = (trees, learning_rate, max_leaves, min_leaf)
    return [n for n, v in zip(names, values, strict=True) if v is not None]


def boosting_params(model: str, l2: float, trees, learning_rate, max_leaves, min_leaf):
    """The trees' parameters for ``--model boosted`` (the options given over the defaults);
    None for the logistic model, which a tree option given beside it is an error for."""
    from signhunter.condense.trees import BoostingParams
    from signhunter.errors import ConfigError

    given = boosted_options_given(trees, learning_rate, max_leaves, min_leaf)
    if model != "boosted":
        if given:
            raise ConfigError(f"{given[0]} is an option of --model boosted, not --model {model}")
        return None
    values = {"n_trees": trees, "learning_rate": learning_rate, "max_leaves": max_leaves}
    values |= {"min_leaf": min_leaf, "l2": l2}
    try:
        return BoostingParams(**{k: v for k, v in values.items() if v is not None})
    except ValueError as err:
        message = str(err)
        for field, flag in _FLAGS.items():  # name the option the user typed
            message = message.replace(f"boosting {field} ", f"{flag} ({field}) ")
        raise ConfigError(message) from None


_FLAGS = {
    "n_trees": "--trees",
    "learning_rate": "--learning-rate",
    "max_leaves": "--max-leaves",
    "min_leaf": "--min-leaf",
    "l2": "--l2",
}
