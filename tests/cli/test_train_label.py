"""``signhunter train label-confidence`` and ``condense --label-model``, through the Typer app."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from signhunter.cli.app import build_app
from signhunter.condense.label_confidence import load_label_confidence
from signhunter.tables import read_table, write_table
from tests.cli.test_train_confidence import _tables


def _with_misread(tmp_path):
    """Four segments of signs A and B (and a far ghost); in two of them B is read as Z: 8 true
    positives, 6 labels right."""
    tables, truth = _tables(tmp_path, segments=("a", "b", "c", "d"))
    for path in tables[2:]:
        t = read_table(path, "tracks")
        t.loc[t["track_id"] == 2, "label"] = "Z"
        write_table(t, path, "tracks")
    return tables, truth


def test_train_label_confidence_and_condense_with_it(tmp_path):
    app, runner = build_app(), CliRunner()
    tables, truth = _with_misread(tmp_path)
    out = tmp_path / "label.json"
    args = ["train", "label-confidence", *map(str, tables), "--out", str(out)]
    args += [a for t in truth for a in ("--truth", str(t))]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "label confidence from 8 true positives (6 labels right)" in r.stderr
    model = load_label_confidence(out)
    assert "signhunter train label-confidence" in model.provenance["command"]
    assert json.loads(out.read_text())["provenance"]["right"] == 6
    signs_path = tmp_path / "signs.parquet"
    base = ["condense", str(tables[2]), "-o", str(signs_path), "--sign-filter", "none"]
    r = runner.invoke(app, [*base, "--label-model", str(out)])
    assert r.exit_code == 0, r.output
    with_own = read_table(signs_path, "signs").set_index("sign_id")["label_confidence"]
    r = runner.invoke(app, base)
    shipped = read_table(signs_path, "signs").set_index("sign_id")["label_confidence"]
    assert not with_own.equals(shipped)  # the user's model, not the shipped one, was used
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    r = runner.invoke(app, [*base, "--label-model", str(bad)])
    assert r.exit_code != 0 and str(bad) in r.stderr and "Traceback" not in r.output
    assert len(r.stderr.strip().splitlines()) == 1


def test_train_label_confidence_errors_are_one_line(tmp_path):
    app, runner = build_app(), CliRunner()
    tables, truth = _tables(tmp_path)  # every label right: nothing to learn wrong from
    args = ["train", "label-confidence", *map(str, tables), "--out", str(tmp_path / "l.json")]
    r = runner.invoke(app, [*args, "--truth", str(truth[0]), "--truth", str(truth[1])])
    assert r.exit_code != 0 and "need at least two right and two wrong labels" in r.stderr
    r = runner.invoke(app, [*args, "--truth", str(truth[0])])
    assert r.exit_code != 0 and "1 --truth folder(s) for 2 tracks table(s)" in r.stderr
    for result in (r,):
        assert "Traceback" not in result.output
        assert len(result.stderr.strip().splitlines()) == 1
