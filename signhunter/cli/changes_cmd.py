"""``signhunter changes`` (two surveys' signs in, a changes table out) and
``signhunter evaluate-changes`` (a changes table against a synthetic world's truth)."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.changes.config import CHANGE_TYPES, NO_CLAIM, UNCONFIRMED, UNSURVEYED, ChangesConfig
from signhunter.cli.common import handle_errors, stderr_console
from signhunter.cli.options import metrics_output_option, table_output_option
from signhunter.evaluate.config import DEFAULT_RADIUS_M

_D = ChangesConfig()


def register(app: typer.Typer) -> None:
    app.command("changes")(changes_command)
    app.command("evaluate-changes")(evaluate_changes_command)


@handle_errors
def changes_command(
    old: str = typer.Argument(
        ..., help="The older survey's signs table (Parquet), or its run folder."
    ),
    new: str = typer.Argument(
        ..., help="The newer survey's signs table (Parquet), or its run folder."
    ),
    output: str | None = table_output_option("changes"),
    level: float = typer.Option(
        _D.level,
        "--level",
        help="Chi-square level of the same-place test (2 degrees of freedom): two positions "
        "inside this ellipse of their summed covariances are one place.",
    ),
    sigma: float = typer.Option(
        _D.sigma_m,
        "--sigma",
        help="Per-axis position sigma (m) of a sign without covariance columns (grown by "
        "spread_m^2 / n_views where the table has them).",
    ),
    floor: float = typer.Option(
        _D.floor_m,
        "--floor",
        help="Sigma (m) added on both axes to a table's own covariance (what it leaves out: "
        "the survey's GPS bias).",
    ),
    gate: float = typer.Option(
        _D.gate_m, "--gate", help="Signs of one label farther apart (m) are never one sign."
    ),
    align: bool = typer.Option(
        _D.align,
        "--align/--no-align",
        help="Remove each road's survey-to-survey offset (median displacement of the "
        "same-label pairs) before testing for movement.",
    ),
    coverage: bool = typer.Option(
        True,
        "--coverage/--no-coverage",
        help="With cameras.parquet or detections.parquet beside a signs table (a run folder): a "
        "sign the other survey's camera never had in view is unsurveyed, not removed or added.",
    ),
    evidence: float = typer.Option(
        _D.evidence_m,
        "--evidence",
        help="With sightings.parquet (else detections.parquet) beside the signs: a sign left "
        "unpaired that the other survey boxed (a look-alike label: one MUTCD series and look) "
        "within this many metres is unconfirmed, not removed or added; a replacement whose old "
        "label's look the new survey still boxed there (or whose new one the old survey had) "
        "is split, each sign judged as unpaired (0: off).",
    ),
    evidence_score: float = typer.Option(
        _D.evidence_score,
        "--evidence-score",
        help="The least det_score x sign_score of a box read as evidence (a table detected at "
        "a higher cut has none under its own).",
    ),
    evidence_frames: int = typer.Option(
        _D.evidence_frames,
        "--evidence-frames",
        help="The frames with such a detection that make a sign unconfirmed.",
    ),
    min_label_score: float = typer.Option(
        _D.min_label_score,
        "--min-label-score",
        help="A label change between two signs either of which scores under this (in the "
        "--label-trust column) is not trusted: the pair is judged by position alone.",
    ),
    label_trust: str = typer.Option(
        _D.label_trust,
        "--label-trust",
        help="The column a label change is trusted by: label_score (the vote's share) or "
        "label_confidence (the probability that the label is right; a table without it is "
        "read by its label_score).",
    ),
    look_alike_changes: bool = typer.Option(
        _D.look_alike_changes,
        "--look-alike-changes/--no-look-alike-changes",
        help="Trust a label change between two codes of one look (one MUTCD series and look, "
        "D10-2 and D10-3: the codes a reading confuses) as a replacement.",
    ),
    min_claim_confidence: float = typer.Option(
        _D.min_claim_confidence,
        "--min-claim-confidence",
        help="A sign left unpaired whose own confidence is under this is unconfirmed, not "
        "removed or added (0: off).",
    ),
) -> None:
    """Pair two surveys of the same roads and classify every sign: unchanged, moved, replaced,
    added or removed.

    Roads pair by segment name without a leading year folder (2013/seg_000 is seg_000);
    signs of different roads are never paired. A sign moved by less than its position
    uncertainty (a Mahalanobis test on the two positions, with the signs' covariances where the
    tables carry cov_ee_m2, cov_en_m2, cov_nn_m2) is unchanged.
    """
    from signhunter.changes.coverage import cameras_in
    from signhunter.changes.stage import detect_changes
    from signhunter.tables import read_table, resolve_output

    config = ChangesConfig(
        level=level,
        sigma_m=sigma,
        floor_m=floor,
        gate_m=gate,
        align=align,
        evidence_m=evidence,
        evidence_frames=evidence_frames,
        evidence_score=evidence_score,
        min_claim_confidence=min_claim_confidence,
        min_label_score=min_label_score,
        label_trust=label_trust,
        look_alike_changes=look_alike_changes,
    )
    dest = resolve_output(output, "changes table")
    old, new = (str(Path(p) / "signs.parquet") if Path(p).is_dir() else p for p in (old, new))
    old_df, new_df = read_table(old, "signs"), read_table(new, "signs")
    dets = [detections_beside(p) if coverage or evidence > 0 else None for p in (old, new)]
    cams = [
        cameras_in(Path(p).parent, d) if coverage and p != "-" else None
        for p, d in zip((old, new), dets, strict=True)
    ]
    result = detect_changes(
        old_df,
        new_df,
        config,
        old,
        new,
        old_cameras=cams[0],
        new_cameras=cams[1],
        old_detections=dets[0],
        new_detections=dets[1],
    )
    where = result.write(dest)
    render_changes(result.summary, stderr_console(), where)


def detections_beside(signs_path: str):
    """The boxes of the survey beside a signs table (``sightings.parquet``, else
    ``detections.parquet``: its camera poses and what it saw), or None (and for standard
    input)."""
    from signhunter.changes.coverage import detections_in

    return None if signs_path == "-" else detections_in(Path(signs_path).parent)


def render_changes(s, console, where: str = "") -> None:
    """The closing lines of ``changes`` (and of each year pair of ``run``)."""
    years = ""
    if s.old_year is not None or s.new_year is not None:
        years = f" {s.old_year or '?'} -> {s.new_year or '?'}"
    kinds = (*CHANGE_TYPES, *(k for k in NO_CLAIM if s.counts.get(k)))
    counts = ", ".join(f"{s.counts[k]} {k}" for k in kinds)
    console.print(
        f"changes{years}: {len(s.roads)} road(s): {counts}" + (f" -> {where}" if where else ""),
        soft_wrap=True,
    )
    if s.fallback:
        src = ", ".join(f"{n} from {k}" for k, n in s.uncertainty.items() if n)
        why = (
            f"no {', '.join(s.missing_columns)} column(s)"
            if s.missing_columns
            else "some rows without a usable covariance"
        )
        console.print(
            f"position uncertainty: {why}, so fell back to the default sigma ({src})",
            soft_wrap=True,
        )
    if s.coverage:
        console.print(
            f"coverage: the camera poses of the {' and '.join(s.coverage)} "
            f"survey{'s' if len(s.coverage) > 1 else ''} "
            f"({s.counts.get(UNSURVEYED, 0)} sign(s) unsurveyed, "
            f"{s.counts.get(UNCONFIRMED, 0)} unconfirmed)",
            soft_wrap=True,
        )
    if s.evidence:
        cuts = ", ".join(f"{k} {v:g}" for k, v in s.evidence.items())
        console.print(
            f"seen again: the other survey's boxes (down to a score of {cuts})", soft_wrap=True
        )
    if s.shifts:
        shift = ", ".join(
            f"{r} {v['east_m']:+.1f} E {v['north_m']:+.1f} N m ({v['pairs']} pairs)"
            for r, v in s.shifts.items()
        )
        console.print(f"survey offsets removed: {shift}", soft_wrap=True)
    for label, roads in (("old", s.roads_only_old), ("new", s.roads_only_new)):
        if roads:
            console.print(
                f"[yellow]warning:[/] {len(roads)} road(s) only in the {label} survey, left "
                f"out: {', '.join(roads[:5])}" + (" ..." if len(roads) > 5 else ""),
                soft_wrap=True,
            )


@handle_errors
def evaluate_changes_command(
    changes: str = typer.Argument(..., help="The changes table (Parquet); '-' reads stdin."),
    truth: Path = typer.Option(
        ...,
        "--truth",
        show_default=False,
        help="The synthetic world (synth --years), or its truth/signs.parquet.",
    ),
    years: tuple[int, int] | None = typer.Option(
        None,
        "--years",
        help="The two survey years (default: those the changes table records).",
        show_default=False,
    ),
    radius: float = typer.Option(
        DEFAULT_RADIUS_M,
        "--radius",
        help="A predicted sign matches a truth sign of its year within this many metres.",
    ),
    output: str | None = metrics_output_option(),
) -> None:
    """Score a changes table against the truth of a synthetic world: precision and recall per
    change type.

    Each year's signs match that year's truth within the radius (as evaluate matches them); a
    predicted change is right when its signs matched the physical sign(s) whose true change
    it names (docs/changes.md).
    """
    from signhunter.changes.scoring import score_changes
    from signhunter.changes.truth import ViewGeometry, read_truth_poses, read_truth_signs
    from signhunter.errors import ConfigError
    from signhunter.evaluate.config import EvaluateConfig
    from signhunter.evaluate.metrics import metrics_json
    from signhunter.tables import STDIO, atomic_write_text, read_table

    EvaluateConfig(radius_m=radius)  # a bad radius fails first
    out = None
    if output is not None or not _stdout_is_terminal():
        from signhunter.tables import resolve_output

        out = resolve_output(output, "metrics")
    table = read_table(changes, "changes")
    meta = table.attrs.get("signhunter", {})
    old_year, new_year = years or (meta.get("old_year"), meta.get("new_year"))
    if old_year is None or new_year is None:
        raise ConfigError(
            f"{changes}: the changes table does not record its survey years: give --years OLD NEW"
        )
    truth_signs = read_truth_signs(truth)
    poses, geometry = read_truth_poses(truth), ViewGeometry.of_world(truth)
    metrics = score_changes(
        table, truth_signs, int(old_year), int(new_year), radius, poses, geometry
    )
    metrics["truth"] = str(truth)
    text = metrics_json(metrics)
    if out == STDIO:
        typer.echo(text, nl=False)
    elif out is not None:
        atomic_write_text(Path(out), text)
    render_scores(metrics, stderr_console(), "" if out in (None, STDIO) else out)


def _stdout_is_terminal() -> bool:
    import sys

    return sys.stdout is None or sys.stdout.isatty()


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3f}"


def render_scores(m: dict, console, where: str = "") -> None:
    """The table of ``evaluate-changes``: per change type, predicted, right, truth, found,
    precision and recall."""
    from rich.table import Table

    table = Table(
        title=f"changes {m['old_year']} -> {m['new_year']} against the truth "
        f"(signs within {m['radius_m']:g} m)",
        title_justify="left",
    )
    for name in ("", "pred.", "right", "ign.", "truth", "found", "prec.", "recall", "F1"):
        table.add_column(name, justify="left" if not name else "right")
    for t in CHANGE_TYPES:
        s = m["per_type"][t]
        table.add_row(
            t,
            str(s["predicted"]),
            str(s["right"]),
            str(s["ignored"]),
            str(s["truth"]),
            str(s["found"]),
            _fmt(s["precision"]),
            _fmt(s["recall"]),
            _fmt(s["f1"]),
        )
    console.print(table)
    det = ", ".join(
        f"{y}: precision {_fmt(d['precision'])} recall {_fmt(d['recall'])}"
        for y, d in m["detection"].items()
    )
    console.print(f"signs against each year's truth: {det}" + (f" -> {where}" if where else ""))


def render_years(summary, console) -> None:
    """The closing lines of ``run`` over yearly surveys: each year's run, each pair's changes
    and, with truth, their scores."""
    from signhunter.condense.stage import summary_note

    for year, s in summary.runs.items():
        m = s.metrics
        scores = ""
        if m is not None:
            scores = (
                f"; precision {_fmt(m['precision'])}, recall {_fmt(m['recall'])}, "
                f"F1 {_fmt(m['f1'])}"
            )
        console.print(
            f"{year}: {s.segments} segment(s), {s.frames} frames -> {s.detections} detections "
            f"-> {s.tracks} tracks -> {s.signs} signs{scores}",
            soft_wrap=True,
        )
        if s.condense is not None and (note := summary_note(s.condense)):
            console.print(f"{year} condense: {note.removeprefix('; ')}", soft_wrap=True)
    for pair, c in summary.changes.items():
        render_changes(c, console, str(summary.run_dir / str(pair[1]) / "changes.parquet"))
        if pair in summary.scores:
            render_scores(summary.scores[pair], console)
    console.print(f"run folder: {summary.run_dir} (one folder per year)")
