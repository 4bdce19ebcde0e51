"""One writer per output: a second writer is refused in one line, a dead writer's lock is
taken over, and a finished writer leaves no lock."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from signhunter.errors import OutputError
from signhunter.locks import lock_path, output_lock


def test_a_second_writer_is_refused_while_the_first_holds_the_lock(tmp_path):
    out = tmp_path / "d.parquet"
    with output_lock(out) as lock:
        assert lock == tmp_path / ".d.parquet.lock" and lock.is_file()
        with pytest.raises(OutputError, match=rf"pid {os.getpid()} .* is writing d.parquet"):
            with output_lock(out):
                pass
    assert not lock_path(out).exists()  # released


def test_the_lock_of_a_writer_that_died_is_taken_over(tmp_path):
    """kill -9 leaves the lock file: its pid is gone, so the next writer takes it."""
    out = tmp_path / "run"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    lock_path(out).write_text(json.dumps({"pid": int(dead.stdout), "host": socket.gethostname()}))
    with output_lock(out):
        held = json.loads(lock_path(out).read_text())
        assert held["pid"] == os.getpid()
    assert not lock_path(out).exists()


def test_a_live_writer_elsewhere_is_not_taken_over(tmp_path):
    out = tmp_path / "d.parquet"
    lock_path(out).write_text(json.dumps({"pid": 1, "host": "another-host"}))
    with pytest.raises(OutputError, match="pid 1 on another-host"):
        with output_lock(out):
            pass
