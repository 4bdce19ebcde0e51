"""``signhunter evaluate``: predicted signs against the annotated truth (metrics, matches)."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, stderr_console
from signhunter.cli.options import radius_option, stdin_table_argument
from signhunter.evaluate.config import EvaluateConfig

_D = EvaluateConfig()
TOP_CLASSES = 10  # classes shown on screen (all of them are in metrics.json)
MAX_NAMED = 5  # segments named in a warning before "and N more"


def register(app: typer.Typer) -> None:
    app.command("evaluate")(evaluate_command)


@handle_errors
def evaluate_command(
    signs: str = stdin_table_argument("signs"),
    truth: Path = typer.Option(
        ...,
        "--truth",
        show_default=False,
        help="Segment folder(s) root (ARTS v2 or synthetic), or an annotations table (Parquet).",
    ),
    radius: float = radius_option(_D.radius_m),
    match_class: bool = typer.Option(
        _D.match_class, "--match-class", help="Also require the same label (default: any class)."
    ),
    label_cost: float = typer.Option(
        _D.label_cost_m,
        "--label-cost",
        help="Metres a label disagreement adds to a pair's distance when choosing which truth "
        "sign a prediction pairs with (the signs of one post); never changes TP/FP/FN.",
    ),
    output: Path | None = typer.Option(
        None,
        "-o",
        "--output",
        help="Folder for metrics.json and matches.parquet; without it, metrics.json goes to "
        "standard output when that is piped.",
    ),
) -> None:
    """Score predicted signs against the annotated truth (TP within a radius).

    Matching is one-to-one within each segment: the most pairs within the radius, then the
    least total Haversine distance. Reports TP/FP/FN, precision, recall, F1 and the GPS error
    of the TPs, overall, per class and per segment.
    """
    from signhunter.errors import InputError, SchemaError, output_error
    from signhunter.evaluate.inventory import truth_inventory_of
    from signhunter.evaluate.metrics import metrics_json
    from signhunter.evaluate.stage import evaluate
    from signhunter.tables import atomic_write_text, read_table

    config = EvaluateConfig(  # a bad radius or label cost fails first
        radius_m=radius, match_class=match_class, label_cost_m=label_cost
    )
    if output is not None and output.exists() and not output.is_dir():
        raise InputError("exists and is not a folder (-o takes a folder)", output)
    console = stderr_console()
    source = "<stdin>" if signs == "-" else signs
    try:
        pred = read_table(signs, "signs")
    except SchemaError as err:
        if err.found_kind != "changes":
            raise
        raise SchemaError(
            "is a 'changes' table; score it with signhunter evaluate-changes", err.path
        ) from None
    annotations, truth_segments, problems = load_truth(truth)
    inventory = truth_inventory_of([truth])
    result = evaluate(
        pred, annotations, config, truth_segments, source=source, truth_inventory=inventory
    )
    metrics = result.summary
    metrics["truth"] = str(truth)
    if output is not None:
        try:
            output.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise output_error(err, output) from None
        atomic_write_text(output / "metrics.json", metrics_json(metrics))
        result.write(output / "matches.parquet")
    elif sys.stdout is not None and not sys.stdout.isatty():
        sys.stdout.write(metrics_json(metrics))
        sys.stdout.flush()
    render(metrics, console, problems)
    if output is not None:
        console.print(f"wrote {output / 'metrics.json'} and {output / 'matches.parquet'}")


def load_truth(path: Path):
    """``(annotations, truth_segments, n_problems)`` from a folder or an annotations table."""
    from signhunter.tables import read_table

    if path.is_dir():
        from signhunter.io.segments import read_survey

        survey = read_survey([path])
        return survey.annotations, [s.name for s in survey.segments], len(survey.problems)
    return read_table(path, "annotations"), None, 0


def _fmt(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def render(m: dict, console, problems: int = 0) -> None:
    from rich.markup import escape
    from rich.table import Table

    mode = "same class" if m["match_class"] else "any class"
    table = Table(title=f"evaluation within {m['radius_m']:g} m ({mode})", title_justify="left")
    for name in ("", "TP", "FP", "FN", "prec.", "recall", "F1", "err mean", "median", "p90 m"):
        table.add_column(name, justify="left" if not name else "right")

    def row(name: str, s: dict, style: str | None = None) -> None:
        table.add_row(
            escape(name),
            str(s["tp"]),
            str(s["fp"]),
            str(s["fn"]),
            _fmt(s["precision"]),
            _fmt(s["recall"]),
            _fmt(s["f1"]),
            _fmt(s["error_mean_m"], 2),
            _fmt(s["error_median_m"], 2),
            _fmt(s["error_p90_m"], 2),
            style=style,
        )

    row("all", m, "bold")
    by_size = sorted(
        m["per_class"].items(), key=lambda kv: (-kv[1]["n_truth"], -kv[1]["fp"], kv[0])
    )
    for name, s in by_size[:TOP_CLASSES]:
        row(name, s)
    if len(by_size) > TOP_CLASSES:
        table.add_row(f"... {len(by_size) - TOP_CLASSES} more classes", style="dim")
    console.print(table)
    acc = m.get("label_accuracy")
    console.print(
        f"{m['n_segments']} segment(s), {m['n_truth']} truth signs, {m['n_pred']} predictions; "
        f"label agreement of TPs {_fmt(acc)}"
        + (
            f"; {problems} problem(s) reading the truth (see signhunter inspect)"
            if problems
            else ""
        )
    )
    render_inventory(m, console)
    if m["n_truth"] == 0:
        console.print("[yellow]warning:[/] the truth holds no signs: recall is undefined")
    missing = m["segments_missing_truth"]
    if missing:
        named = ", ".join(escape(s) for s in missing[:MAX_NAMED])
        more = f" and {len(missing) - MAX_NAMED} more" if len(missing) > MAX_NAMED else ""
        console.print(
            f"[yellow]warning:[/] {len(missing)} segment(s) of the signs are not in the truth "
            f"({named}{more}); their signs count as FP",
            soft_wrap=True,
        )


def render_inventory(m: dict, console) -> None:
    """The inventory figures of the TPs, and the most frequent label confusions."""
    from rich.markup import escape

    from signhunter.evaluate.inventory import top_confusions

    parts = [
        ("label confidence mean", m.get("label_confidence_mean"), 3),
        ("Brier", m.get("label_confidence_brier"), 3),
        ("side", m.get("side_accuracy"), 3),
        ("facing median deg", m.get("facing_error_median_deg"), 1),
        ("ellipse 50 %", m.get("ellipse_coverage_50"), 3),
        ("ellipse 90 %", m.get("ellipse_coverage_90"), 3),
        ("post grouping", m.get("post_grouping_accuracy"), 3),
        ("post pairs recall", m.get("post_pair_recall"), 3),
        ("precision", m.get("post_pair_precision"), 3),
    ]
    shown = [f"{name} {_fmt(v, d)}" for name, v, d in parts if v is not None]
    if shown:
        console.print("inventory of TPs: " + ", ".join(shown), soft_wrap=True)
    wrong = top_confusions(m.get("label_confusion") or {})
    if wrong:
        console.print(
            "most confused labels (truth -> predicted): "
            + ", ".join(f"{escape(t)} -> {escape(p)} {n}" for t, p, n in wrong),
            soft_wrap=True,
        )
