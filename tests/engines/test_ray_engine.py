"""The ray engine on a local 2-CPU Ray cluster (started here, loopback only): the same tables
as the local engine byte for byte, a killed run and a killed actor resumed with no frame lost
or doubled, and the bad inputs in one line (an address that does not answer, the missing
extra, an export of another version). Skipped without Ray (``pip install 'signhunter[ray]'``)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import detect_world as world_mod
import pandas as pd
import pytest

from signhunter.detect.config import DetectConfig
from signhunter.engines import EngineConfig, make_engine
from signhunter.errors import ConfigError, ModelError, WorkStopped

# 4-frame chunks, 2-frame batches over 3-frame segments: batches straddle segments; the random
# tiny model scores about 0.012, so this cut keeps some 20 boxes a frame
CFG = DetectConfig(score_threshold=0.0125, num_workers=0, chunk_frames=4, batch_size=2)
RAY = EngineConfig("ray")


@pytest.fixture(scope="module")
def cluster():
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.data")
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        object_store_memory=100 * 2**20,
        _node_ip_address="127.0.0.1",
    )
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """(root, survey, model folder, the local engine's detections at one torch thread)."""
    import torch

    from signhunter.detect.builders import build_model
    from signhunter.detect.weights import save_model
    from signhunter.io.segments import read_survey

    root = tmp_path_factory.mktemp("rayworld")
    world_mod.write_world(root / "w", n_segments=4, n_frames=3)
    torch.manual_seed(0)
    save_model(build_model(world_mod.tiny_config()).eval(), root / "model")
    survey = read_survey([root / "w"])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the actors' count: the same float sums, the same bytes
    try:
        local = make_engine().detect_survey(survey, root / "model", CFG)
    finally:
        torch.set_num_threads(threads)
    return root, survey, root / "model", local


def _bytes(result, path: Path) -> bytes:
    result.write(path)
    return path.read_bytes()


@pytest.mark.slow
def test_ray_gives_the_local_engines_tables_byte_for_byte(cluster, setup, tmp_path):
    from signhunter.track.config import TrackConfig

    _, survey, model, local = setup
    ray_engine, here = make_engine(RAY), make_engine()
    got = ray_engine.detect_survey(survey, model, CFG, work_dir=tmp_path / ".d.parts")
    assert len(got.table) > 0 and got.summary == local.summary
    assert _bytes(got, tmp_path / "ray.parquet") == _bytes(local, tmp_path / "local.parquet")
    cfg = TrackConfig(method="geometric")
    tracks = [e.track(local.table, cfg, upstream=local.metadata) for e in (ray_engine, here)]
    assert tracks[0].summary.tracks == tracks[1].summary.tracks > 4
    assert _bytes(tracks[0], tmp_path / "rt.parquet") == _bytes(tracks[1], tmp_path / "lt.parquet")
    signs = [e.condense(tracks[1].table, upstream=tracks[1].metadata) for e in (ray_engine, here)]
    assert signs[0].summary == signs[1].summary
    assert _bytes(signs[0], tmp_path / "rs.parquet") == _bytes(signs[1], tmp_path / "ls.parquet")


class Interrupted(Exception):
    pass


@pytest.mark.slow
def test_a_killed_run_resumes_with_its_finished_segments(cluster, setup, tmp_path):
    _, survey, model, local = setup
    work = tmp_path / ".d.parquet.parts"

    def stop_after_one(done, total, info=""):
        raise Interrupted  # the driver dies after its first part is saved

    with pytest.raises(Interrupted):
        make_engine(RAY).detect_survey(survey, model, CFG, work_dir=work, progress=stop_after_one)
    assert len(list(work.glob("part-*.json"))) == 1
    again = make_engine(RAY).detect_survey(survey, model, CFG, work_dir=work)
    assert again.summary.reused_chunks == 1
    pd.testing.assert_frame_equal(again.table, local.table)


def _map_workers() -> list[int]:
    """The pids of Ray Data's actor processes on this machine (their title names them)."""
    pids = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and b"MapWorker" in (d / "cmdline").read_bytes():
                pids.append(int(d.name))
        except OSError:
            continue
    return pids


@pytest.mark.slow
def test_a_killed_actor_loses_and_doubles_no_frame(cluster, setup, tmp_path):
    """SIGKILL to an actor once the first segment is in: Ray Data restarts it and retries its
    segment, or the run stops in one WorkStopped line and the next call resumes; either way
    the table is the uninterrupted one."""
    _, survey, model, local = setup
    work = tmp_path / ".d.parquet.parts"
    killed = []

    def kill_one(done, total, info=""):
        if not killed:
            pids = _map_workers()
            assert pids, "no Ray Data actor process found"
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    try:
        got = make_engine(RAY).detect_survey(survey, model, CFG, work_dir=work, progress=kill_one)
    except WorkStopped as err:
        print("stopped:", err)
        assert "\n" not in str(err) and "run the same command again" in str(err)
        got = make_engine(RAY).detect_survey(survey, model, CFG, work_dir=work)
        assert got.summary.reused_chunks >= 1
    assert killed
    pd.testing.assert_frame_equal(got.table, local.table)


def test_an_address_that_does_not_answer_is_one_line(setup):
    _, survey, model, _ = setup
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"127.0.0.1:{port}"
    t0 = time.perf_counter()
    code = (
        "import sys; from signhunter.cli.app import main; sys.argv = ['signhunter', *sys.argv[1:]];"
        " main()"
    )
    r = subprocess.run(
        [sys.executable, "-c", code, "detect", str(survey.roots["seg0"]), "-o", "-",
         "--model", str(model), "--engine", "ray", "--address", address],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    if "needs Ray" in r.stderr:
        pytest.skip("Ray is not installed")
    assert r.returncode != 0 and f"no Ray cluster answers at {address}" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert time.perf_counter() - t0 < 60


def test_without_ray_the_engine_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(ConfigError, match=r"pip install 'signhunter\[ray\]'") as err:
        make_engine(RAY)
    assert "\n" not in str(err.value)


def test_help_does_not_import_ray():
    code = (
        "import sys; from signhunter.cli.app import main; sys.argv = ['signhunter', 'detect',"
        " '--help']\ntry:\n    main()\nexcept SystemExit:\n    pass\nassert 'ray' not in"
        " sys.modules, 'ray imported'"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-500:]


def test_an_export_of_another_version_is_one_line_through_the_engine(cluster, setup, tmp_path):
    import json
    import shutil
    from dataclasses import replace

    from signhunter.modelio import sha256_of

    pytest.importorskip("onnxruntime")
    _, survey, model, _ = setup
    folder = tmp_path / "model"
    shutil.copytree(model, folder)
    (folder / "dense.onnx").write_bytes(b"graph")
    doc = {
        "format": "signhunter-dense",
        "format_version": 99,
        "weights_sha256": sha256_of(folder / "model.safetensors"),
        "file_bytes": 5,
    }
    (folder / "dense.onnx.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="export format version 99") as err:
        make_engine(RAY).detect_survey(survey, folder, replace(CFG, runtime="onnx"))
    assert "\n" not in str(err.value)


@pytest.mark.slow
def test_run_on_ray_writes_the_local_runs_tables(cluster, setup, tmp_path):
    """``signhunter run --engine ray`` (detect on actors, track and condense as tasks) against
    ``signhunter run``, both on one torch thread: the same three tables, byte for byte."""
    import torch
    from typer.testing import CliRunner

    from signhunter.cli.app import build_app
    from signhunter.tables import read_table

    root, _, model, _ = setup
    threads = torch.get_num_threads()
    try:
        for name, extra in (("local", []), ("ray", ["--engine", "ray"])):
            r = CliRunner().invoke(
                build_app(),
                ["run", str(root / "w"), "-o", str(tmp_path / name), "--model", str(model),
                 "--score-threshold", "0.0125", "--threads", "1", *extra],
            )  # fmt: skip
            assert r.exit_code == 0, r.output[-1500:]
    finally:
        torch.set_num_threads(threads)
    for table in ("detections", "tracks"):
        local = (tmp_path / "local" / f"{table}.parquet").read_bytes()
        assert (tmp_path / "ray" / f"{table}.parquet").read_bytes() == local, table
    # the signs' metadata names the tracks file it came from: RUN/tracks.parquet of each run
    signs = [read_table(tmp_path / name / "signs.parquet", "signs") for name in ("local", "ray")]
    pd.testing.assert_frame_equal(signs[1], signs[0])
    meta = [dict(t.attrs["signhunter"], source=None) for t in signs]
    assert meta[1] == meta[0]
