"""What every command shares: the stderr console, the error boundary, progress bars.

Commands print only to standard error, so standard output stays free for a table in a pipeline.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from signhunter.errors import SignhunterError


def stderr_console() -> Console:
    """The console of every message: soft-wrapped, so a line that names a file (an error, a
    skip) stays one line whatever the terminal's width, for a reader and for ``grep``."""
    return Console(stderr=True, highlight=False, soft_wrap=True)


def print_error(message) -> None:
    """The one red line of every expected failure, on stderr."""
    from rich.markup import escape

    # the message is text, never markup: "[x]" in a path or a value stays as written
    stderr_console().print(f"[bold red]error:[/] {escape(str(message))}", soft_wrap=True)


def handle_errors(fn: Callable) -> Callable:
    """Turn an expected failure into one red line on stderr and its exit code; no traceback."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except SignhunterError as err:
            print_error(err)
            raise typer.Exit(err.exit_code) from None
        except KeyboardInterrupt:
            stderr_console().print("[bold red]interrupted[/]")
            raise typer.Exit(130) from None

    return wrapper


def progress(console: Console | None = None, transient: bool = False) -> Progress:
    """The progress bar every long command uses (on stderr)."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console or stderr_console(),
        transient=transient,
    )


def track_progress(items: Iterable, total: int, description: str, console: Console | None = None):
    """Iterate ``items`` under a progress bar."""
    with progress(console) as bar:
        task = bar.add_task(description, total=total, info="")
        for item in items:
            yield item
            bar.advance(task)


def set_torch_threads(threads: int | None) -> None:
    """``--threads``: torch's CPU threads in this process (None or 0: torch's default)."""
    if threads:
        import torch

        torch.set_num_threads(threads)


def training_command(trainer: str, paths, params: dict) -> str:
    """The exact ``signhunter train TRAINER`` command, every option given spelled out (a flag
    pair as ``--x`` / ``--no-x``, a repeatable option once per value), to record with weights."""
    import shlex

    args = ["signhunter", "train", trainer, *[str(p) for p in paths]]
    for name, value in params.items():
        if name == "paths" or value is None:
            continue
        flag = "--" + name.replace("_", "-")
        if isinstance(value, bool):
            args.append(flag if value else "--no-" + name.replace("_", "-"))
        elif isinstance(value, list):
            for v in value:
                args += [flag, str(v)]
        else:
            args += [flag, str(value)]
    return shlex.join(args)


def read_sources(paths, weights=None):
    """``(survey, sources)`` of a trainer's paths: each path is one data source (its segments,
    its mixing weight from ``weights``, default 1), named by the path as given. Segment names
    are unique across the paths (two sources that both hold ``seg_000`` get longer names, as
    :func:`~signhunter.io.segments.find_segments` makes them for one call)."""
    from signhunter.errors import ConfigError, InputError
    from signhunter.io.segments import find_segments, read_survey

    weights = list(weights or [])
    if weights and len(weights) != len(paths):
        raise ConfigError(
            f"--weight given {len(weights)} times for {len(paths)} paths: give one per path, "
            "in order"
        )
    if any(w <= 0 for w in weights):
        raise ConfigError(f"--weight {weights}: expected positive weights")
    every = find_segments(paths)  # one call: names unique over all the paths
    by_folder = {s.path.resolve(): s for s in every}
    groups, seen = [], set()
    for p in paths:
        group = [by_folder[s.path.resolve()] for s in find_segments([p])]
        if any(s.name in seen for s in group):
            raise InputError("holds segments of an earlier path: give each source once", p)
        seen.update(s.name for s in group)
        groups.append(group)
    survey = read_survey(every)
    sources = [
        (str(p), [seg.name for seg in g], w)
        for p, g, w in zip(paths, groups, weights or [1.0] * len(paths), strict=True)
    ]
    return survey, sources


def read_detections_for(paths, survey):
    """The detections tables ``paths`` (a trainer's ``--negatives`` / ``--unboxed``), their
    segments renamed to the names ``survey`` gives the same folders: a table made by
    ``detect data/train/seg_000`` says ``seg_000``, a trainer over ``data/train data/backdrop``
    calls it ``train/seg_000``. A segment is matched by its folder (the table's ``segments``
    metadata); one whose folder the survey does not hold keeps its name (and matches nothing)."""
    from pathlib import Path

    import pandas as pd

    from signhunter.tables import read_table

    by_folder = {Path(folder).resolve(): name for name, folder in survey.roots.items()}
    parts = []
    for path in paths:
        df = read_table(path, "detections")
        folders = df.attrs.get("signhunter", {}).get("segments") or {}
        names = {
            str(seg): by_folder.get(Path(folder).resolve(), str(seg))
            for seg, folder in folders.items()
            if isinstance(folder, str)
        }
        segment = [names.get(s, s) for s in df["segment"]]
        parts.append(df.assign(segment=segment))
    return pd.concat(parts, ignore_index=True)


def staged_inputs(paths, stage_dir=None, console: Console | None = None) -> list:
    """``paths`` with each URI (``s3://...``, ``gs://...``, ``file://...``) replaced by its
    local copy, staged first through pyarrow's file systems (:mod:`signhunter.io.remote`,
    incremental, with a progress bar); local paths pass as they are, as Paths."""
    from pathlib import Path

    from rich.markup import escape

    from signhunter.io import remote

    out = []
    for p in paths:
        if not remote.is_uri(p):
            out.append(Path(p))
            continue
        with progress(console, transient=True) as bar:
            task = bar.add_task(f"staging {remote.shown(str(p))}", total=None, info="")
            done = remote.stage(
                str(p), stage_dir, lambda d, t, task=task: bar.update(task, completed=d, total=t)
            )
        if console is not None:
            console.print(
                f"staged {escape(done.uri)} -> {escape(str(done.folder))}: {done.files} files, "
                f"{done.copied} copied ({done.bytes_copied / 1e6:.1f} MB), {done.kept} unchanged"
            )
        out.append(done.folder)
    return out
