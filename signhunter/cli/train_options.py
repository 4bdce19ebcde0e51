"""Option definitions shared by the trainers that fit on annotated tracks (``train confidence``,
``train label-confidence``)."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.options import required_argument


def annotated_tracks_argument():
    return required_argument(
        "Tracks tables (from `signhunter track`) of annotated segments no other model was "
        "trained on."
    )


def truth_folders_option():
    return typer.Option(
        [],
        "--truth",
        help="The annotated segments of each tracks table, one per table in order (default: "
        "the segments named in each table's metadata).",
    )


def match_radius_option(help: str):
    return typer.Option(15.0, "--radius", help=help)


def check_fit_options(radius: float, l2: float, truth: list[Path], paths: list[Path]) -> None:
    """A positive radius, ``--l2`` >= 0, and one --truth folder per tracks table or none."""
    from signhunter.errors import ConfigError, InputError
    from signhunter.evaluate.config import EvaluateConfig

    EvaluateConfig(radius_m=radius)  # a radius that is not a positive number fails here
    if not l2 >= 0:
        raise ConfigError(f"--l2 must be >= 0, got {l2}")
    if truth and len(truth) != len(paths):
        raise InputError(
            f"{len(truth)} --truth folder(s) for {len(paths)} tracks table(s): give one per "
            "table, in order, or none",
            ", ".join(map(str, truth)),
        )


def truth_of(tracks, path: Path, folder: Path | None):
    """``(annotations, segment names)`` of a tracks table: from ``folder`` (its --truth), else
    from the segments named in the table's metadata; a one-line InputError naming ``path``."""
    from signhunter.cli.evaluate_cmd import load_truth
    from signhunter.errors import InputError
    from signhunter.io.segments import read_survey

    if folder is not None:
        annotations, segments, _ = load_truth(folder)
        return annotations, segments
    roots = (tracks.attrs.get("signhunter", {}) or {}).get("segments") or {}
    if not roots:
        raise InputError("no --truth and no segments in the table's metadata", path)
    survey = read_survey(list(roots.values()))
    return survey.annotations, [s.name for s in survey.segments]
