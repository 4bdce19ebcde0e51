"""Expected failures.

Everything a user can cause (a bad path, a corrupt file, a table with the wrong columns, a
model folder from another version) raises a subclass of :class:`SignhunterError` whose message
is one line naming the file and the problem. The CLI prints that line and exits non-zero;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

from pathlib import Path


class SignhunterError(Exception):
    """Base of every expected failure; ``str(err)`` is the one-line message for the user."""

    exit_code = 1

    def __init__(self, message: str, path: str | Path | None = None):
        self.path = None if path is None else str(path)
        self.message = message
        super().__init__(f"{self.path}: {message}" if self.path else message)


class InputError(SignhunterError):
    """A path or input file that cannot be used (missing, corrupt, empty)."""


class SchemaError(SignhunterError):
    """A table whose columns or types are not what the stage expects; ``found_kind`` the kind
    of table the file says it is, where that is another (a command can then name the one that
    reads it)."""

    def __init__(self, message: str, path: str | Path | None = None, found_kind: str | None = None):
        super().__init__(message, path)
        self.found_kind = found_kind


class ModelError(SignhunterError):
    """A model folder that is incomplete, corrupt, or of another version."""


class WorkStopped(SignhunterError):
    """Long work stopped before its end by something outside it (a worker process killed);
    what was finished is kept, and the same command resumes from it."""


class OutputError(SignhunterError):
    """An output that cannot be written: a read-only folder, a full disk, a folder where a
    file goes (:func:`output_error` turns the operating system's error into one line)."""


def output_error(err: OSError, path: str | Path) -> OutputError:
    """The one-line OutputError for an OSError raised while writing ``path``."""
    import errno

    messages = {
        errno.EACCES: "cannot write here: permission denied",
        errno.EPERM: "cannot write here: permission denied",
        errno.EROFS: "cannot write here: read-only file system",
        errno.ENOSPC: "cannot write: no space left on the device",
        errno.EDQUOT: "cannot write: disk quota exceeded",
        errno.EISDIR: "is a folder; give a file name to write",
        errno.ENOTDIR: "a part of this path is a file, not a folder",
        errno.ENOENT: "folder does not exist",
    }
    reason = messages.get(err.errno, f"cannot write ({err.strerror or err})")
    return OutputError(reason, path)


class ConfigError(SignhunterError):
    """An option value out of range or an unknown name."""

    exit_code = 2


def unknown_name(kind: str, name: str, choices) -> ConfigError:
    """The error for a name lookup miss, in the form 'expected one of ...'."""
    options = ", ".join(sorted(choices))
    return ConfigError(f"unknown {kind} {name!r}: expected one of {options}")
