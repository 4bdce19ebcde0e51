from __future__ import annotations

from pathlib import Path

import pytest
from arts_builders import lund_dir, sign, write_arts_frame
from typer.testing import CliRunner

from signhunter.cli.app import build_app
from signhunter.tables import read_table

LUND = lund_dir()


def _segment(seg: Path, n: int = 3) -> None:
    for i in range(n):
        obj = sign(f"{i % 2}_D1-1_44.1_-73.2", "D1-1", (2, 3, 20, 30), 44.1, -73.2, "Right", True)
        write_arts_frame(seg, str(i), lat=44.1 + i * 1e-4, heading=0.0, objects=[obj])


def _run(*args):
    return CliRunner().invoke(build_app(), ["inspect", *map(str, args)])


def test_summary_and_tables(tmp_path):
    _segment(tmp_path / "root" / "seg1")
    _segment(tmp_path / "root" / "seg2", 2)
    (tmp_path / "root" / "seg2" / "Annotations" / "1.xml").write_text("<annotation><oops")
    res = _run(
        tmp_path / "root",
        "--frames",
        tmp_path / "f.parquet",
        "--annotations",
        tmp_path / "a.parquet",
    )
    assert res.exit_code == 0, res.output
    err = res.stderr
    assert "segments" in err and "2 (arts 2)" in err
    assert "frames" in err and "4 (1 skipped)" in err
    assert "annotated signs  3" in err  # 0_ and 1_ in seg1, 0_ in seg2
    assert "D1-1 4" in err and "Right 4" in err
    assert "frame spacing" in err and "median 11.1 m" in err
    assert "bad-xml 1" in err and str(tmp_path / "root" / "seg2" / "Annotations" / "1.xml") in err
    frames = read_table(tmp_path / "f.parquet", "frames")
    ann = read_table(tmp_path / "a.parquet", "annotations")
    assert len(frames) == 4 and len(ann) == 4
    assert sorted(set(frames["segment"])) == ["seg1", "seg2"]
    assert frames.attrs["signhunter"]["table"] == "frames"
    assert res.stdout == ""  # stdout stays free for a pipeline


def test_lund(tmp_path):
    if not LUND.is_dir():
        pytest.skip("no Lund images here")
    res = _run(LUND)
    assert res.exit_code == 0
    assert "29" in res.stderr and "trajectory 29" in res.stderr and "none" in res.stderr


@pytest.mark.parametrize("case", ["missing", "empty"])
def test_bad_path_is_one_line(tmp_path, case):
    path = tmp_path / "nope"
    if case == "empty":
        path.mkdir()
    res = _run(path)
    assert res.exit_code != 0
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(path) in lines[0]
    assert "Traceback" not in res.output


def test_strict_and_verify(tmp_path):
    _segment(tmp_path / "seg")
    good = (tmp_path / "seg" / "JPEGImages" / "1.jpg").read_bytes()
    (tmp_path / "seg" / "JPEGImages" / "1.jpg").write_bytes(good[: good.rfind(b"\xff\xda") + 30])
    assert _run(tmp_path / "seg", "--strict").exit_code == 0  # the header alone looks fine
    res = _run(tmp_path / "seg", "--strict", "--verify")
    assert res.exit_code == 1
    assert "corrupt-image 1" in res.stderr and "1.jpg" in res.stderr
    assert _run(tmp_path / "seg", "--verify").exit_code == 0


def test_both_tables_to_stdout_is_refused(tmp_path):
    _segment(tmp_path / "seg")
    res = _run(tmp_path / "seg", "--frames", "-", "--annotations", "-")
    assert res.exit_code == 2 and "standard output" in res.stderr
