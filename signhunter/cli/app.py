"""The ``signhunter`` Typer app. Each command lives in its own module and registers itself here.

A command appears in ``signhunter --help`` when it works, not before.
"""

from __future__ import annotations

import importlib
import inspect
import re

import typer

from signhunter import __version__

# modules under signhunter.cli that define ``register(app)``, in the order shown by --help
COMMAND_MODULES = (
    "inspect_cmd",
    "synth_cmd",
    "draw_cmd",
    "frames_cmd",
    "detect_cmd",
    "track_cmd",
    "condense_cmd",
    "evaluate_cmd",
    "changes_cmd",
    "export_cmd",
    "report_cmd",
    "run_cmd",
    "evaluate_detector_cmd",
    "export_model_cmd",
    "train_cmd",
)


def _version(value: bool):
    if value:
        typer.echo(f"signhunter {__version__}")
        raise typer.Exit()


def build_app() -> typer.Typer:
    app = typer.Typer(
        name="signhunter",
        help="Detect, track and geolocate traffic signs in low-frame-rate geotagged street "
        "imagery.",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        rich_markup_mode="rich",
    )

    @app.callback()
    def _root(
        version: bool = typer.Option(
            False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ):
        """signhunter: street imagery in, a map of traffic signs out."""

    for name in COMMAND_MODULES:
        importlib.import_module(f"signhunter.cli.{name}").register(app)
    _short_helps(app)
    return app


def summary_line(doc: str | None, limit: int = 72) -> str:
    """One line for a command list from a docstring: its first sentence, whitespace collapsed
    (a hard-wrapped docstring would reach rich as line breaks mid-sentence), cut before its
    first ':' or '(' where the sentence is longer than ``limit``."""
    text = " ".join((doc or "").strip().split("\n\n")[0].split())
    first = re.split(r"(?<=[.!?])\s", text, maxsplit=1)[0].rstrip(".")
    if len(first) > limit:
        first = re.split(r":\s|\s\(", first, maxsplit=1)[0]
    return first


_LIST_ITEM = re.compile(r"^\s*(?:[-*]|\d+\.)\s")


def reflowed(doc: str | None) -> str:
    """A docstring as help text: paragraphs kept, the hard wraps inside each joined (rich would
    print them as line breaks mid-sentence); a list item ("- ", "* ", "1. ") and a line
    indented deeper than the paragraph start a line of their own."""
    out = []
    for para in inspect.cleandoc(doc or "").split("\n\n"):
        lines: list[str] = []
        for line in para.splitlines():
            if not lines or _LIST_ITEM.match(line) or line.startswith("    "):
                lines.append(line.rstrip())
            else:
                lines[-1] = f"{lines[-1]} {line.strip()}"
        out.append("\n".join(lines))
    return "\n\n".join(out)


def _short_helps(app: typer.Typer) -> None:
    """Give every command (and sub-app) without one a ``short_help`` made by :func:`summary_line`
    and its own ``--help`` the docstring :func:`reflowed`."""
    for info in app.registered_commands:
        doc = info.help or inspect.getdoc(info.callback)
        if info.short_help is None:
            info.short_help = summary_line(doc)
        info.help = reflowed(doc)
    for group in app.registered_groups:
        _short_helps(group.typer_instance)


def main() -> None:
    build_app()()
