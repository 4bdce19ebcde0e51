from __future__ import annotations

from cli_helpers import synth_world
from typer.testing import CliRunner

from signhunter.cli.app import build_app


def test_synth_writes_segments_and_a_summary(tmp_path):
    out = tmp_path / "w"
    options = ["--segments", 1, "--frames", 3, "--seed", 2, "--size", "320x180"]
    r = synth_world(out, *options, "--environment", "rural")
    assert "wrote 1 segment(s)" in r.output and "frames/s" in r.output
    assert len(list((out / "seg_000" / "JPEGImages").glob("*.jpg"))) == 3
    assert (out / "truth" / "signs.parquet").exists()


def test_synth_years_write_one_folder_per_year(tmp_path):
    out = tmp_path / "y"
    r = CliRunner().invoke(
        build_app(),
        ["synth", str(out), "--segments", "1", "--frames", "2", "--years", "2", "--size", "160x90"],
    )
    assert r.exit_code == 0, r.output
    assert (out / "2012" / "seg_000").is_dir() and (out / "2013" / "seg_000").is_dir()


def test_synth_bad_options_give_one_line(tmp_path):
    r = CliRunner().invoke(build_app(), ["synth", str(tmp_path / "x"), "--size", "huge"])
    assert r.exit_code == 2 and "WIDTHxHEIGHT" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(build_app(), ["synth", str(tmp_path / "x"), "--environment", "moon"])
    assert r.exit_code == 2 and "expected one of" in r.output
