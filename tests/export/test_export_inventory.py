"""The inventory fields (condense.md) reach every export format."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from signhunter.export.writer import export_signs

INVENTORY = {
    "label_score": np.array([0.8, 1.0], dtype=np.float32),
    "label_runner_up": ["W1-1", None],
    "label_runner_up_score": np.array([0.2, 0.0], dtype=np.float32),
    "side": ["left", "right"],
    "facing_deg": np.array([180.0, 90.5], dtype=np.float32),
    "first_seen": [12.5, np.nan],
    "last_seen": [15.5, np.nan],
    "cov_ee_m2": [4.0, 1.0],
    "cov_en_m2": [0.5, 0.0],
    "cov_nn_m2": [9.0, 1.0],
    "post_id": np.array([0, 1], dtype=np.int64),
    "slot": np.array([0, 0], dtype=np.int32),
}


@pytest.fixture
def signs() -> pd.DataFrame:
    base = pd.DataFrame(
        {
            "sign_id": np.array([4, 9], dtype=np.int64),
            "segment": ["s1", "s1"],
            "label": ["R1-1", "W1-1"],
            "lat": [44.1679, 44.1680],
            "lon": [-73.2520, -73.2521],
        }
    )
    return base.assign(**INVENTORY)


def test_geojson_and_csv_carry_the_inventory(signs, tmp_path):
    export_signs(signs, tmp_path / "s.geojson")
    props = json.loads((tmp_path / "s.geojson").read_text())["features"][0]["properties"]
    assert props["side"] == "left" and props["facing_deg"] == 180.0
    assert (props["cov_nn_m2"], props["post_id"], props["label_runner_up"]) == (9.0, 0, "W1-1")
    export_signs(signs, tmp_path / "s.csv")
    back = pd.read_csv(tmp_path / "s.csv")
    assert set(INVENTORY) <= set(back.columns)
    assert back["cov_en_m2"].tolist() == [0.5, 0.0]


@pytest.mark.parametrize("suffix", [".gpkg", ".kml"])
def test_gdal_formats_carry_the_inventory(signs, tmp_path, suffix):
    pyogrio = pytest.importorskip("pyogrio", reason="pyogrio (GDAL) is not installed")

    export_signs(signs, tmp_path / f"s{suffix}")
    meta, _, _, fields = pyogrio.raw.read(tmp_path / f"s{suffix}")
    names = [str(c).lower() for c in meta["fields"]]
    assert {c.lower() for c in INVENTORY} <= set(names)
    assert list(fields[names.index("side")]) == ["left", "right"]
