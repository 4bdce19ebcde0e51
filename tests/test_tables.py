"""The stage tables: declared schemas, checked reads, atomic writes, stdin/stdout."""

from __future__ import annotations

import io
import sys

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from signhunter import tables
from signhunter.errors import ConfigError, InputError, SchemaError


def detections(n: int = 3) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    return pd.DataFrame(
        {
            "detection_id": np.arange(n, dtype=np.int64),
            "segment": ["s0"] * n,
            "image": [f"JPEGImages/{i}.jpg" for i in range(n)],
            "frame": np.arange(n, dtype=np.int32),
            "camera_lat": 44.0 + rng.random(n) * 1e-3,
            "camera_lon": -73.0 + rng.random(n) * 1e-3,
            "camera_heading": np.full(n, 90.0, dtype=np.float32),
            "x1": np.full(n, 10.0, np.float32),
            "y1": np.full(n, 20.0, np.float32),
            "x2": np.full(n, 30.0, np.float32),
            "y2": np.full(n, 40.0, np.float32),
            "label": ["R1-1"] * n,
            "score": np.full(n, 0.9, np.float32),
            "forward_m": np.full(n, 12.0, np.float32),
            "left_m": np.full(n, -3.0, np.float32),
            "lat": 44.0 + rng.random(n) * 1e-3,
            "lon": -73.0 + rng.random(n) * 1e-3,
        }
    )


def test_round_trip_keeps_values_types_and_extra_columns(tmp_path):
    df = detections()
    df["my_note"] = ["a", "b", "c"]
    path = tmp_path / "d.parquet"
    tables.write_table(df, path, "detections", metadata={"segments": {"s0": "/data/s0"}})
    back = tables.read_table(path, "detections")
    assert list(back.columns[: len(tables.DETECTIONS.names)]) == tables.DETECTIONS.names
    assert back["my_note"].tolist() == ["a", "b", "c"]
    np.testing.assert_array_equal(back["lat"].to_numpy(), df["lat"].to_numpy())  # never rounded
    assert back["frame"].dtype == np.int32 and back["camera_heading"].dtype == np.float32
    assert back.attrs["signhunter"]["segments"] == {"s0": "/data/s0"}
    assert back.attrs["signhunter"]["table"] == "detections"


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    lats=st.lists(st.floats(-89.9, 89.9), min_size=0, max_size=6),
    extra=st.text(max_size=5),
)
def test_hypothesis_round_trip(tmp_path, lats, extra):
    n = len(lats)
    df = detections(n) if n else tables.empty_frame("detections")
    if n:
        df["lat"] = lats
    df["extra"] = [extra] * n
    path = tmp_path / "h.parquet"
    tables.write_table(df, path, "detections")
    back = tables.read_table(path, "detections")
    assert back["lat"].tolist() == list(lats)
    assert back["extra"].tolist() == [extra] * n


def test_missing_column_names_file_and_column(tmp_path):
    path = tmp_path / "bad.parquet"
    pq.write_table(pa.Table.from_pandas(detections().drop(columns=["score"])), path)
    with pytest.raises(SchemaError) as err:
        tables.read_table(path, "detections")
    assert str(path) in str(err.value) and "score" in str(err.value)
    assert "\n" not in str(err.value)


def test_table_of_another_stage_is_named(tmp_path):
    path = tmp_path / "signs.parquet"
    signs = pd.DataFrame(
        {
            "sign_id": [1],
            "segment": ["s"],
            "label": ["R1-1"],
            "lat": [44.0],
            "lon": [-73.0],
            "score": [0.5],
            "n_detections": [3],
            "first_frame": [0],
            "last_frame": [2],
            "method": ["foi"],
        }
    )
    tables.write_table(signs, path, "signs")
    with pytest.raises(
        SchemaError, match="this is a 'signs' table; a 'detections' table is expected"
    ):
        tables.read_table(path, "detections")


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (lambda df: df.assign(label=[1, 2, 3]), r"column 'label' .*expected string, found int64"),
        (lambda df: df.assign(lat=df["lat"].astype(np.float32)), "expected double, found float"),
    ],
    ids=["wrong-type", "float32-position"],
)
def test_a_column_of_another_type_names_expected_and_found(tmp_path, change, says):
    path = tmp_path / "bad.parquet"
    pq.write_table(pa.Table.from_pandas(change(detections())), path)
    with pytest.raises(SchemaError, match=says):
        tables.read_table(path, "detections")


def test_int64_frame_is_accepted_and_range_checked(tmp_path):
    df = detections()
    df["frame"] = df["frame"].astype(np.int64)
    path = tmp_path / "ok.parquet"
    pq.write_table(pa.Table.from_pandas(df), path)
    assert tables.read_table(path, "detections")["frame"].dtype == np.int32
    df["frame"] = [0, 1, 2**40]
    pq.write_table(pa.Table.from_pandas(df), path)
    with pytest.raises(SchemaError, match="column 'frame'"):
        tables.read_table(path, "detections")


def test_a_nan_position_is_a_null_that_tracking_refuses(tmp_path):
    from signhunter.track.stage import check_detections

    df = detections()
    df.loc[1, "lon"] = np.nan  # a missing position (detect --boxes-only) is written as null
    tables.write_table(df, tmp_path / "x.parquet", "detections")
    back = tables.read_table(tmp_path / "x.parquet", "detections")
    assert back["lon"].isna().tolist() == [False, True] + [False] * (len(df) - 2)
    with pytest.raises(SchemaError, match=r"1 row\(s\) have no position .*first at row 1"):
        check_detections(back, "x.parquet")


@pytest.mark.parametrize("bad", [np.inf, -np.inf])
def test_infinite_position_is_refused_on_write_and_read(tmp_path, bad):
    df = detections()
    df.loc[1, "lon"] = bad
    with pytest.raises(SchemaError, match=r"column 'lon' .*first at row 1"):
        tables.write_table(df, tmp_path / "x.parquet", "detections")
    path = tmp_path / "y.parquet"
    pq.write_table(pa.Table.from_pandas(df), path)
    with pytest.raises(SchemaError, match=str(path)):
        tables.read_table(path, "detections")


def test_not_parquet_and_missing_file(tmp_path):
    junk = tmp_path / "junk.parquet"
    junk.write_bytes(b"hello")
    with pytest.raises(InputError, match="not a readable Parquet file"):
        tables.read_table(junk, "detections")
    with pytest.raises(InputError, match="no such file"):
        tables.read_table(tmp_path / "none.parquet", "detections")
    with pytest.raises(ConfigError, match="expected one of"):
        tables.read_table(junk, "nonsense")


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    path = tmp_path / "d.parquet"
    tables.write_table(detections(2), path, "detections")
    before = path.read_bytes()

    def boom(f):
        f.write(b"half a file")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        tables.atomic_write(path, boom)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["d.parquet"]  # no temporary left behind


class _Pipe(io.TextIOWrapper):
    def isatty(self) -> bool:
        return False


def test_stdin_and_stdout(monkeypatch):
    out = _Pipe(io.BytesIO())
    monkeypatch.setattr(sys, "stdout", out)
    assert tables.resolve_output(None) == "-"
    tables.write_table(detections(), "-", "detections")
    data = out.buffer.getvalue()
    monkeypatch.setattr(sys, "stdin", _Pipe(io.BytesIO(data)))
    back = tables.read_table("-", "detections")
    assert len(back) == 3
    monkeypatch.setattr(sys, "stdin", _Pipe(io.BytesIO(b"")))
    with pytest.raises(InputError, match="standard input is empty"):
        tables.read_table("-", "detections")


def test_no_output_on_a_terminal(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stdout", Tty())
    with pytest.raises(ConfigError, match="give -o FILE"):
        tables.resolve_output(None)


@pytest.mark.parametrize("kind", sorted(tables.SCHEMAS))
def test_every_schema_writes_an_empty_table(tmp_path, kind):
    path = tmp_path / f"{kind}.parquet"
    tables.write_table(tables.empty_frame(kind), path, kind)
    assert tables.read_table(path, kind).columns.tolist() == tables.get_schema(kind).names


def test_tracks_extend_detections():
    assert tables.TRACKS.names[: len(tables.DETECTIONS.names)] == tables.DETECTIONS.names
    assert tables.TRACKS.names[-1] == "track_id"


def test_written_files_get_the_usual_mode(tmp_path):
    import os
    import stat

    path = tmp_path / "d.parquet"
    tables.write_table(detections(1), path, "detections")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask


@pytest.mark.parametrize(("column", "value"), [("lat", 200.0), ("lon", -500.0), ("lat", -90.5)])
def test_a_position_out_of_range_is_refused_by_name(tmp_path, column, value):
    """lat 200 / lon -500 in a signs table used to reach GeoJSON as they were."""
    row = {"sign_id": 1, "segment": "a", "label": "R1-1", "lat": 44.0, "lon": -73.0,
           "score": 0.5, "n_detections": 1, "first_frame": 0, "last_frame": 0,
           "method": "weighted"}  # fmt: skip
    df = pd.DataFrame([{**row, column: value}])
    with pytest.raises(SchemaError, match=rf"column '{column}' .* outside \[-\d+, \d+\] degrees"):
        tables.write_table(df, tmp_path / "s.parquet", "signs")
    tables.write_table(pd.DataFrame([row]), tmp_path / "ok.parquet", "signs")  # in range: written
    assert tables.read_table(tmp_path / "ok.parquet", "signs")["lat"].iloc[0] == 44.0
