"""Output-side faults: each is one line naming the path, before any work where it can be."""

from __future__ import annotations

import errno
import os

import pandas as pd
import pytest
from typer.testing import CliRunner

from signhunter.cli.app import build_app
from signhunter.errors import OutputError
from signhunter.tables import atomic_write_text, write_table

SIGN = dict(
    sign_id=1, segment="a", label="R1-1", lat=44.0, lon=-73.0, score=0.5, n_detections=1,
    first_frame=0, last_frame=0, method="weighted",
)  # fmt: skip


def _cli(argv):
    r = CliRunner().invoke(build_app(), argv, env={"COLUMNS": "200"})
    return r.exit_code, r.output


@pytest.fixture
def signs(tmp_path):
    path = tmp_path / "signs.parquet"
    write_table(pd.DataFrame([SIGN]), path, "signs")
    return path


@pytest.mark.parametrize(
    "argv",
    [
        ["detect", "{data}", "-o", "{dir}"],
        ["condense", "{signs}", "-o", "{dir}"],
        ["export", "{signs}", "-o", "{dir}"],
    ],
)
def test_an_output_that_is_a_folder_is_refused_before_any_work(tmp_path, signs, argv):
    folder = tmp_path / "out.parquet"
    folder.mkdir()
    if argv[0] == "export":
        folder = tmp_path / "out.geojson"
        folder.mkdir()
    argv = [a.format(data=tmp_path, dir=folder, signs=signs) for a in argv]
    code, out = _cli(argv)
    assert code == 1 and f"{folder}: is a folder; give a file name to write" in out
    assert "Traceback" not in out and len(out.strip().splitlines()) == 1


def test_run_into_a_file_is_refused_before_any_work(tmp_path):
    target = tmp_path / "run.txt"
    target.write_text("not a folder")
    code, out = _cli(["run", str(tmp_path), "-o", str(target)])
    assert code == 1 and f"{target}: is a file; give a folder for the run" in out
    assert len(out.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("number", "says"),
    [
        (errno.ENOSPC, "no space left on the device"),
        (errno.EROFS, "read-only file system"),
        (errno.EACCES, "permission denied"),
    ],
)
def test_a_failing_write_is_one_line_and_leaves_no_temporary(tmp_path, monkeypatch, number, says):
    """A disk that fills (or a folder gone read-only) while the file is written: simulated at
    fsync, the last step before the rename."""

    def fail(_fd):
        raise OSError(number, os.strerror(number))

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(OutputError, match=says):
        atomic_write_text(tmp_path / "x.json", "{}")
    assert list(tmp_path.iterdir()) == []  # neither the file nor its temporary


def test_a_full_disk_during_export_is_one_line(tmp_path, signs, monkeypatch):
    def fail(_fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", fail)
    code, out = _cli(["export", str(signs), "-o", str(tmp_path / "s.geojson")])
    assert code == 1 and "s.geojson: cannot write: no space left on the device" in out
    assert "Traceback" not in out and not (tmp_path / "s.geojson").exists()


def test_a_disk_that_fills_during_synth_is_one_line_and_leaves_no_partial(tmp_path, monkeypatch):
    from pathlib import Path

    real = Path.write_bytes

    def full(self, data):
        if self.suffix == ".jpg":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", full)
    out = tmp_path / "world"
    code, text = _cli(["synth", str(out), "--segments", "1", "--frames", "2", "--seed", "1"])
    assert code == 1 and "no space left on the device" in text and "Traceback" not in text
    assert not list(out.glob(".*.partial"))  # the partial segment is gone


def test_evaluate_into_a_file_given_as_its_folder_is_one_line(tmp_path, signs):
    target = tmp_path / "metrics"
    target.write_text("a file, not a folder")
    code, out = _cli(["evaluate", str(signs), "--truth", str(tmp_path), "-o", str(target)])
    assert code == 1 and "is not a folder" in out and "Traceback" not in out
