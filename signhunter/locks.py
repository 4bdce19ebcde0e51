"""One writer per output: a lock file beside it for as long as a long stage writes it.

Two ``detect -o d.parquet`` (or two ``run -o RUN``) at once would share a resume folder and
each remove the other's parts. :func:`output_lock` creates ``.NAME.lock`` (exclusive create,
the writer's pid and host inside) and removes it at the end; a second writer is refused in one
line naming the lock and the pid holding it. A lock whose process is gone (killed, crashed:
same host, no such pid) is stale and taken over, so ``kill -9`` never leaves an output
unwritable.
"""

from __future__ import annotations

import json
import os
import socket
from contextlib import contextmanager
from pathlib import Path

from signhunter.errors import OutputError, output_error


def lock_path(output: str | Path) -> Path:
    p = Path(output)
    return p.parent / f".{p.name}.lock"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def _holder(path: Path) -> dict | None:
    """The lock's ``{"pid": int, "host": str}``, or None for a lock that says nothing usable
    (unreadable, not ours, a half-written file): such a lock is stale."""
    try:
        doc = json.loads(path.read_text())
        return {"pid": int(doc["pid"]), "host": str(doc["host"])}
    except (OSError, ValueError, TypeError, KeyError):
        return None


@contextmanager
def output_lock(output: str | Path):
    """Hold the lock of ``output`` (a file or a run folder) while the body writes it."""
    path = lock_path(output)
    me = {"pid": os.getpid(), "host": socket.gethostname()}
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            held = _holder(path)
            stale = held is None or (held["host"] == me["host"] and not _alive(held["pid"]))
            if stale:  # a writer that died without removing it
                path.unlink(missing_ok=True)
                continue
            raise OutputError(
                f"another signhunter (pid {held.get('pid')} on {held.get('host')}) is writing "
                f"{Path(output).name}; wait for it, or remove this lock if that process is gone",
                path,
            ) from None
        except OSError as err:
            raise output_error(err, path) from None
        with os.fdopen(fd, "w") as f:
            json.dump(me, f)
        break
    else:  # pragma: no cover - a third writer raced us twice
        raise OutputError("could not take the output's lock", path)
    try:
        yield path
    finally:
        path.unlink(missing_ok=True)
