"""Option definitions shared by several commands, their choices read from the registries.

A name option (a condense method, a tracker, a sign filter) lists what its registry holds, so
a new method shows up in every command's help and choices by being registered, and a typo is
answered before any work, in one line, with the valid names (exit 2).
"""

from __future__ import annotations

from collections.abc import Sequence

import typer

from signhunter.cli.common import stderr_console
from signhunter.errors import unknown_name


def choice_option(
    default: str,
    *flags: str,
    kind: str,
    names: Sequence[str],
    help: str,
    list_names: bool = True,
):
    """A ``typer.Option`` over ``names``, one of them (checked when the command line is
    parsed): ``help``, then (with ``list_names``) the names."""
    names = list(names)
    if list_names and len(names) > 1:
        help = f"{help}: {', '.join(names[:-1])} or {names[-1]}."

    def check(value: str) -> str:
        if value not in names:  # the one red line of every expected error, exit 2
            err = unknown_name(kind, value, names)
            stderr_console().print(f"[bold red]error:[/] {err}", soft_wrap=True)
            raise typer.Exit(err.exit_code)
        return value

    return typer.Option(default, *flags, callback=check, autocompletion=lambda: names, help=help)


def condense_method_option(default: str, *flags: str):
    from signhunter.condense.methods import condenser_names

    return choice_option(
        default,
        *flags,
        kind="condense method",
        names=condenser_names(),
        help="How a track becomes one sign",
    )


def tracker_option(default: str, *flags: str):
    from signhunter.track.trackers import TRACKERS

    return choice_option(
        default,
        *flags,
        kind="tracking method",
        names=tuple(TRACKERS),
        help="Association cost (learned: the similarity network)",
    )


def sign_filter_option(default: str, *flags: str, help: str):
    from signhunter.condense.config import SIGN_FILTERS

    return choice_option(
        default, *flags, kind="sign filter", names=SIGN_FILTERS, help=help, list_names=False
    )
