from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from signhunter.errors import ConfigError, InputError
from signhunter.io.segments import read_survey
from signhunter.synth.config import SynthConfig, parse_size
from signhunter.synth.generate import generate

TINY = SynthConfig(segments=2, frames=6, seed=3, width=480, height=270)


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny") / "world"
    summary = generate(TINY, out)
    return out, summary


def test_same_seed_same_bytes(tiny, tmp_path):
    out, _ = tiny
    generate(TINY, tmp_path / "again")
    assert _digest(out) == _digest(tmp_path / "again")


def test_another_seed_other_bytes(tiny, tmp_path):
    out, _ = tiny
    generate(SynthConfig(segments=2, frames=6, seed=4, width=480, height=270), tmp_path / "b")
    assert _digest(out) != _digest(tmp_path / "b")


def test_layout_reads_back_through_the_arts_reader(tiny):
    out, summary = tiny
    survey = read_survey([out])
    assert survey.problems == []
    assert sorted(survey.roots) == ["seg_000", "seg_001"]
    assert len(survey.frames) == 2 * 6
    truth = pd.read_parquet(out / "truth" / "annotations.parquet")
    got = survey.annotations
    assert len(got) == len(truth) == summary.annotations
    key = ["segment", "frame", "sign_id"]
    m = got.merge(truth, on=key, suffixes=("", "_t"))
    assert len(m) == len(truth)
    assert (m["label"] == m["label_t"]).all()
    assert np.array_equal(m["lat"].to_numpy(), m["lat_t"].to_numpy())  # exact, never rounded
    assert (m["side"] == m["side_t"]).all() and (m["assembly"] == m["assembly_t"]).all()
    # VOC rounding of the writer: edges within half a pixel (a degenerate box grows to 1 px)
    for c in ("x1", "y1", "x2", "y2"):
        assert np.abs(m[c] - m[f"{c}_t"]).max() <= 1.0
    poses = pd.read_parquet(out / "truth" / "poses.parquet")
    f = survey.frames.merge(poses, on=["segment", "frame"], suffixes=("", "_p"))
    assert np.array_equal(f["camera_lat"].to_numpy(), f["camera_lat_p"].to_numpy())
    assert np.allclose(f["camera_heading"], f["camera_heading_p"], atol=1e-4)


def test_config_and_truth_are_written(tiny):
    out, _ = tiny
    meta = json.loads((out / "synth.json").read_text())
    assert meta["config"]["seed"] == 3
    signs = pd.read_parquet(out / "truth" / "signs.parquet")
    assert {"sign_id", "year", "change", "annotated", "not_annotated_reason"} <= set(signs.columns)
    assert not list(out.glob("**/.*.partial"))


def test_refuses_a_non_empty_folder(tiny):
    out, _ = tiny
    with pytest.raises(InputError, match="not empty"):
        generate(TINY, out)


def test_config_checks_values():
    with pytest.raises(ConfigError, match="environment"):
        SynthConfig(environment="moon")
    with pytest.raises(ConfigError, match="frames"):
        SynthConfig(frames=0)
    assert parse_size("320x180") == (320, 180)
    with pytest.raises(ConfigError, match="WIDTHxHEIGHT"):
        parse_size("big")


def test_truth_tables_are_written_through_their_schemas(tiny):
    """Each truth file is a declared table: tagged with its kind, read back by read_table, and
    its declared columns first (extra columns kept)."""
    from signhunter.schema import get_schema
    from signhunter.tables import read_table

    out, _ = tiny
    for name in ("signs", "poses", "views", "annotations"):
        kind = f"truth_{name}"
        df = read_table(out / "truth" / f"{name}.parquet", kind)
        assert df.attrs["signhunter"]["table"] == kind
        assert df.attrs["signhunter"]["synth"]["seed"] == 3
        declared = get_schema(kind).names
        assert list(df.columns[: len(declared)]) == declared
