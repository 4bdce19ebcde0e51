from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from signhunter.errors import ConfigError, InputError
from signhunter.export.geojson import signs_to_geojson
from signhunter.export.writer import export_format, export_signs


@pytest.fixture
def signs() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "sign_id": np.array([4, 9], dtype=np.int64),
            "segment": ["s1", "s2"],
            "label": ["R1-1", "W1-1"],
            "lat": [44.16791234567891, -33.868820123456],
            "lon": [-73.25204987654321, 151.20929912345678],
            "score": np.array([0.75, 0.5], dtype=np.float32),
            "n_detections": np.array([3, 1], dtype=np.int32),
            "first_frame": np.array([0, 7], dtype=np.int32),
            "last_frame": np.array([2, 7], dtype=np.int32),
            "method": ["triangulation", "triangulation"],
            "spread_m": [1.5, np.nan],
            "fallback": ["", "one view"],
        }
    )


def test_geojson_is_lon_lat_with_properties(signs, tmp_path):
    export_signs(signs, tmp_path / "s.geojson")
    data = json.loads((tmp_path / "s.geojson").read_text())
    assert data["type"] == "FeatureCollection" and len(data["features"]) == 2
    f = data["features"][1]
    assert f["geometry"] == {"type": "Point", "coordinates": [151.20929912345678, -33.868820123456]}
    assert f["id"] == 9
    assert f["properties"]["label"] == "W1-1" and f["properties"]["n_detections"] == 1
    assert f["properties"]["spread_m"] is None  # NaN is not JSON
    assert "lat" not in f["properties"] and "lon" not in f["properties"]


def test_csv_round_trips_positions_exactly(signs, tmp_path):
    export_signs(signs, tmp_path / "s.csv")
    back = pd.read_csv(tmp_path / "s.csv", keep_default_na=False, na_values=[""])
    assert list(back.columns) == list(signs.columns)
    assert (back.lat.to_numpy() == signs.lat.to_numpy()).all()
    assert (back.lon.to_numpy() == signs.lon.to_numpy()).all()


def test_csv_defuses_formula_like_text(signs, tmp_path):
    """CSV injection: a label a spreadsheet would run as a formula is written as text."""
    evil = signs.assign(label=['=HYPERLINK("http://x")', "+1", "-cmd", "@SUM(1)"][: len(signs)])
    export_signs(evil, tmp_path / "s.csv")
    back = pd.read_csv(tmp_path / "s.csv", keep_default_na=False, na_values=[""])
    assert list(back["label"]) == ["'" + v for v in evil["label"]]
    assert (back.lat.to_numpy() == signs.lat.to_numpy()).all()  # numbers untouched


@pytest.mark.parametrize(
    "suffix,driver", [(".gpkg", "GPKG"), (".kml", "LIBKML"), (".geojson", "GeoJSON")]
)
def test_gdal_opens_the_file(signs, tmp_path, suffix, driver):
    pyogrio = pytest.importorskip("pyogrio", reason="pyogrio (GDAL) is not installed")
    path = tmp_path / f"s{suffix}"
    export_signs(signs, path)
    info = pyogrio.read_info(path)
    assert info["features"] == 2 and info["geometry_type"] in ("Point", "Unknown")
    assert info["driver"] in (driver, "KML")
    fields = set(info["fields"])
    assert {"sign_id", "segment"} <= fields
    assert "label" in fields or "Name" in fields  # KML: the label is the placemark's name
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"s{suffix}"]  # no temporary left
    if suffix == ".gpkg":
        _, _, _, fields = pyogrio.raw.read(path)
        names = list(info["fields"])
        assert list(fields[names.index("label")]) == ["R1-1", "W1-1"]
        assert list(fields[names.index("sign_id")]) == [4, 9]


def test_export_overwrites_atomically(signs, tmp_path):
    path = tmp_path / "s.gpkg"
    export_signs(signs, path)
    export_signs(signs.iloc[:1], path)
    pyogrio = pytest.importorskip("pyogrio")
    assert pyogrio.read_info(path)["features"] == 1


def test_geojson_of_no_signs(signs):
    assert signs_to_geojson(signs.iloc[:0]) == {"type": "FeatureCollection", "features": []}


def test_unknown_suffix_names_the_choices(tmp_path):
    with pytest.raises(ConfigError, match="expected one of .csv, .geojson, .gpkg, .kml"):
        export_format(tmp_path / "s.shp")


def test_missing_position_or_folder_is_an_input_error(signs, tmp_path):
    with pytest.raises(InputError, match="lat"):
        export_signs(signs.drop(columns="lat"), tmp_path / "s.csv")
    with pytest.raises(InputError, match="folder does not exist"):
        export_signs(signs, tmp_path / "nope" / "s.geojson")
