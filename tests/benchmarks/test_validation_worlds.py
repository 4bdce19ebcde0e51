"""benchmarks.validation_worlds: which stored detections it trusts, the world folders it
keeps, and the commands it runs (``_run`` recorded, nothing detected)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from benchmarks import validation_worlds as vw
from benchmarks.validation_worlds import (
    WorldError,
    make_world,
    read_worlds,
    repoint,
    shipped_settings,
    stored_detections,
)
from signhunter.tables import read_table, write_table

SHA = "abc" * 8
WORLD = {"name": "w", "seed": 7, "segments": 1, "frames": 2}


def _meta(**changes) -> dict:
    meta = {
        "model_sha256": SHA,
        "runtime": "openvino",
        "segments": {"seg_000": "/elsewhere/w/seg_000"},
        **shipped_settings(),
    }
    return {**meta, **changes}


def _detections(n: int = 2) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "detection_id": range(n),
            "segment": ["seg_000"] * n,
            "image": [f"JPEGImages/{i}.jpg" for i in range(n)],
            "frame": range(n),
            "camera_lat": [44.0] * n,
            "camera_lon": [-73.0] * n,
            "camera_heading": [90.0] * n,
            "x1": [10.0] * n,
            "y1": [20.0] * n,
            "x2": [30.0] * n,
            "y2": [40.0] * n,
            "label": ["R1-1"] * n,
            "score": [0.9] * n,
            "forward_m": [12.0] * n,
            "left_m": [-3.0] * n,
            "lat": [44.0001] * n,
            "lon": [-73.0] * n,
        }
    )


def test_the_shipped_worlds_file_names_seven_worlds_of_distinct_seeds():
    worlds = read_worlds()
    assert list(worlds) == ["val", "val2", "val3", "val4", "val5", "val6", "val7"]
    assert [w["seed"] for w in worlds.values()] == [3000, 3100, 3200, 3300, 3400, 3500, 3600]
    # six mixed worlds (highway, rural and town segments) and one of towns alone
    assert [w.get("environment", "mixed") for w in worlds.values()] == ["mixed"] * 6 + ["town"]


def test_stored_detections_are_used_only_when_the_shipped_detector_made_them(tmp_path):
    store = tmp_path / "store"
    store.mkdir()
    assert stored_detections("w", store, "abc") == (None, "none stored")
    write_table(_detections(), store / "w-dets.parquet", "detections", _meta())
    path, why = stored_detections("w", store, SHA)
    assert (path, why) == (store / "w-dets.parquet", "stored")
    where = store / "w-dets.parquet"
    assert stored_detections("w", store, "def" * 8) == (
        None,
        f"{where}: made by detector abcabcabcabc, not the shipped one",
    )
    for meta, why in (
        (_meta(score_threshold=0.3), "made with score_threshold 0.3, not the default 0.5"),
        (_meta(precision="fp16"), "made with precision 'fp16', not the default 'fp32'"),
        (_meta(boxes_only=True), "made with boxes_only True, not the default False"),
        (
            _meta(runtime="onnx-int8"),
            "made on runtime 'onnx-int8', not one of torch, openvino, onnx",
        ),
        ({"segments": {}}, "no recorded detector"),
    ):
        write_table(_detections(), where, "detections", meta)
        assert stored_detections("w", store, SHA) == (None, f"{where}: {why}")
    write_table(_detections(), where, "detections", _meta(runtime="torch"))
    assert stored_detections("w", store, SHA)[1] == "stored"


def test_a_copied_table_points_at_the_world_made_here(tmp_path):
    meta = {"model_sha256": "abc", "segments": {"seg_000": "/elsewhere/w/seg_000"}}
    write_table(_detections(), tmp_path / "stored.parquet", "detections", meta)
    with pytest.raises(WorldError, match=r"stored.parquet: segment\(s\) seg_000 have no folder"):
        repoint(tmp_path / "stored.parquet", tmp_path / "copy.parquet", tmp_path / "data" / "w")
    assert not (tmp_path / "copy.parquet").exists()
    (tmp_path / "data" / "w" / "seg_000").mkdir(parents=True)
    repoint(tmp_path / "stored.parquet", tmp_path / "copy.parquet", tmp_path / "data" / "w")
    copy = read_table(tmp_path / "copy.parquet", "detections")
    assert copy.attrs["signhunter"]["segments"] == {
        "seg_000": str((tmp_path / "data" / "w" / "seg_000").resolve())
    }
    assert copy.attrs["signhunter"]["model_sha256"] == "abc"
    assert len(copy) == 2


def _world_folder(data, **config) -> None:
    folder = data / "w"
    (folder / "seg_000").mkdir(parents=True)
    conf = {"seed": 7, "segments": 1, "frames": 2, **config}
    (folder / "synth.json").write_text(json.dumps({"config": conf}))


@pytest.fixture
def ran(monkeypatch):
    """The commands make_world runs, in order; ``detect`` writes a table of the given meta,
    ``track`` an empty file."""
    calls: list[tuple[str, ...]] = []
    made = {"meta": _meta()}

    def run(*args: str) -> None:
        calls.append(args)
        if args[0] == "detect":
            write_table(_detections(), args[args.index("-o") + 1], "detections", made["meta"])
        if args[0] == "track":
            Path(args[-1]).write_bytes(b"")

    monkeypatch.setattr(vw, "_run", run)
    return calls, made


def test_a_world_with_stored_detections_is_synthesized_and_tracked_not_detected(tmp_path, ran):
    calls, _ = ran
    store, data, runs = tmp_path / "store", tmp_path / "data", tmp_path / "runs"
    store.mkdir()
    write_table(_detections(), store / "w-dets.parquet", "detections", _meta())
    _world_folder(data)  # as synth would have made it
    assert make_world(WORLD, data, runs, store, SHA, keep=False) == "stored"
    dets = runs / "w-dets-ship.parquet"
    assert calls == [("track", str(dets), "-o", str(runs / "e2e" / "w-mot-tracks.parquet"))]
    segments = read_table(dets, "detections").attrs["signhunter"]["segments"]
    assert segments == {"seg_000": str((data / "w" / "seg_000").resolve())}


def test_a_missing_world_is_made_with_its_seed_and_detected_where_none_is_stored(tmp_path, ran):
    calls, _ = ran
    store, data, runs = tmp_path / "store", tmp_path / "data", tmp_path / "runs"
    store.mkdir()
    assert make_world(WORLD, data, runs, store, SHA, keep=False) == "detected"
    folder, dets = str(data / "w"), str(runs / "w-dets-ship.parquet")
    assert calls[0] == ("synth", folder, "--segments", "1", "--frames", "2", "--seed", "7")
    assert calls[1] == ("detect", folder, "-o", dets)
    assert calls[2][0] == "track"
    assert not (store / "w-dets.parquet").exists()


def test_a_world_of_one_environment_is_made_and_checked_with_it(tmp_path, ran):
    calls, _ = ran
    town = {**WORLD, "environment": "town"}
    data, runs, store = tmp_path / "data", tmp_path / "runs", tmp_path / "store"
    store.mkdir()
    assert make_world(town, data, runs, store, SHA, keep=False) == "detected"
    assert calls[0][-2:] == ("--environment", "town")
    # a folder synth made as a mixed world (its record names it, or names none) is not it
    for record in ({"environment": "mixed"}, {}):
        (runs / "w-dets-ship.parquet").unlink()
        folder = tmp_path / f"other-{len(record)}"
        _world_folder(folder, **record)
        with pytest.raises(WorldError, match="synth.json: environment 'mixed', but world w has"):
            make_world(town, folder, runs, store, SHA, keep=False)
        assert make_world(WORLD, folder, runs, store, SHA, keep=False) == "detected"


def test_store_keeps_the_shipped_detectors_table_and_refuses_another(tmp_path, ran):
    calls, made = ran
    store, data, runs = tmp_path / "store", tmp_path / "data", tmp_path / "runs"
    store.mkdir()
    _world_folder(data)
    made["meta"] = _meta(score_threshold=0.3)
    assert make_world(WORLD, data, runs, store, SHA, keep=True) == "detected"
    assert not (store / "w-dets.parquet").exists()
    (runs / "w-dets-ship.parquet").unlink()
    made["meta"] = _meta()
    assert make_world(WORLD, data, runs, store, SHA, keep=True) == "detected, stored"
    assert stored_detections("w", store, SHA)[1] == "stored"
    # what exists is kept: the table under runs/, the tracks; nothing more is run
    n = len(calls)
    assert make_world(WORLD, data, runs, store, SHA, keep=True) == "kept"
    assert calls[n:] == []


def test_a_world_folder_of_another_seed_is_named_not_used(tmp_path, ran):
    calls, _ = ran
    data = tmp_path / "data"
    _world_folder(data, seed=8)
    with pytest.raises(WorldError, match=r"synth.json: seed 8, but world w has 7"):
        make_world(WORLD, data, tmp_path / "runs", tmp_path / "store", SHA, keep=False)
    (data / "w" / "synth.json").write_text("{}")
    with pytest.raises(WorldError, match="synth.json: not a synth world's record"):
        make_world(WORLD, data, tmp_path / "runs", tmp_path / "store", SHA, keep=False)
    assert calls == []


def test_the_command_names_a_wrong_world_folder_and_exits_non_zero(tmp_path, ran, capsys):
    calls, _ = ran
    (tmp_path / "val").mkdir()
    (tmp_path / "val" / "synth.json").write_text(
        json.dumps({"config": {"seed": 1, "segments": 6, "frames": 60}})
    )
    assert vw.main(["val", "--data", str(tmp_path), "--runs", str(tmp_path / "runs")]) == 1
    err = capsys.readouterr().err
    assert (
        err == f"error: {tmp_path / 'val' / 'synth.json'}: seed 1, but world val has 3000"
        " (move the folder away to make the world)\n"
    )
    assert calls == []
    with pytest.raises(SystemExit):
        vw.main(["val9"])
    assert "unknown world(s) val9; expected one of val, val2" in capsys.readouterr().err


def test_every_validation_world_has_the_shipped_detectors_detections_stored():
    # the defaults are chosen on these tables: a new detector must store its own (--store)
    from signhunter.detect.weights import model_fingerprint

    fingerprint = model_fingerprint()
    for name, world in read_worlds().items():
        path, why = stored_detections(name, vw.STORE, fingerprint)
        assert why == "stored", why
        meta = read_table(path, "detections").attrs["signhunter"]
        assert sorted(meta["segments"]) == [f"seg_{k:03d}" for k in range(world["segments"])]


def test_a_corrupt_stored_table_is_named_in_one_line(tmp_path, ran, capsys, monkeypatch):
    calls, _ = ran
    store = tmp_path / "store"
    store.mkdir()
    (store / "val-dets.parquet").write_bytes(b"not parquet")
    monkeypatch.setattr(vw, "STORE", store)
    data = tmp_path / "data"
    (data / "val").mkdir(parents=True)
    (data / "val" / "synth.json").write_text(
        json.dumps({"config": {"seed": 3000, "segments": 6, "frames": 60}})
    )
    assert vw.main(["val", "--data", str(data), "--runs", str(tmp_path / "runs")]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {store / 'val-dets.parquet'}: not a readable Parquet file")
    assert err.count("\n") == 1
    assert calls == []
