"""``synth --hfov``: worlds seen through another camera, for measuring detect's --camera."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from signhunter.cli.app import build_app


def _synth(out, hfov):
    argv = ["synth", str(out), "--segments", "1", "--frames", "4", "--seed", "3"]
    return CliRunner().invoke(
        build_app(), [*argv, "--size", "320x180", "--environment", "rural", "--hfov", str(hfov)]
    )


def test_synth_hfov_renders_the_same_signs_through_a_wider_lens(tmp_path):
    for hfov in (65, 90):
        r = _synth(tmp_path / f"w{hfov}", hfov)
        assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "w90" / "synth.json").read_text())["config"]["hfov_deg"] == 90.0
    a65, a90 = (
        pd.read_parquet(tmp_path / f"w{h}" / "truth" / "annotations.parquet") for h in (65, 90)
    )
    both = a65.merge(a90, on=["image", "sign_id"], suffixes=("_65", "_90"))
    both = both[(both["y1_65"] > 1) & (both["y2_65"] < 179) & (both["y1_90"] > 1)]
    assert len(both) > 0
    # h = f H / Z: the same sign from the same pose is f90 / f65 as tall
    ratio = (both["y2_90"] - both["y1_90"]) / (both["y2_65"] - both["y1_65"])
    want = np.tan(np.radians(32.5)) / np.tan(np.radians(45.0))
    assert abs(float(np.median(ratio)) - want) < 0.08


def test_synth_hfov_out_of_range_is_one_line(tmp_path):
    r = _synth(tmp_path / "w", 150)
    assert r.exit_code == 2 and "hfov_deg must be between 20 and 120, got 150" in r.output
