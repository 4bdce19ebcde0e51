"""Fault injection: ``detect`` killed with SIGKILL at every part boundary and during the final
rename, then run again, gives the table of an uninterrupted run (and never a half file)."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

import detect_world as world_mod
import pandas as pd
import pytest
import torch

from signhunter.detect.builders import build_model
from signhunter.detect.weights import save_model
from signhunter.tables import read_table

pytestmark = pytest.mark.slow  # a dozen short detect processes

N_FRAMES = 3

# run the CLI in a child that SIGKILLs itself at the chosen point (a real kill -9: no
# finally, no atexit, the lock and the parts left as a crash leaves them)
CHILD = """
import os, signal, sys
import signhunter.detect.parts as parts
import signhunter.tables as tables
where, at = sys.argv[1], int(sys.argv[2])
if where == "part":
    save = parts.save_part
    def killing(work_dir, chunk, *a, **k):
        save(work_dir, chunk, *a, **k)
        if chunk == at:
            os.kill(os.getpid(), signal.SIGKILL)
    parts.save_part = killing
elif where == "rename":
    replace = os.replace
    def killing_replace(src, dst):
        if str(dst).endswith("d.parquet"):
            os.kill(os.getpid(), signal.SIGKILL)
        replace(src, dst)
    tables.os.replace = killing_replace
from signhunter.cli.app import main
sys.argv = ["signhunter", *sys.argv[3:]]
main()
"""


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("kill")
    world_mod.write_world(root / "w", n_segments=1, n_frames=N_FRAMES)
    torch.manual_seed(0)
    save_model(build_model(world_mod.tiny_config()).eval(), root / "model")
    return root


def _detect(root, out, *inject):
    argv = ["detect", str(root / "w"), "-o", str(out), "--model", str(root / "model"),
            "--chunk", "1", "--workers", "0", "--threads", "1",
            "--score-threshold", "0"]  # fmt: skip
    cmd = [sys.executable, "-c", CHILD, *(inject or ("none", "-1")), *argv]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)


@pytest.fixture(scope="module")
def whole(setup):
    out = setup / "whole" / "d.parquet"
    out.parent.mkdir()
    r = _detect(setup, out)
    assert r.returncode == 0, r.stderr[-1500:]
    return read_table(out, "detections")


@pytest.mark.parametrize("at", range(N_FRAMES))
def test_killed_after_any_part_resumes_to_the_same_table(setup, whole, tmp_path, at):
    out = tmp_path / "d.parquet"
    killed = _detect(setup, out, "part", str(at))
    assert killed.returncode == -9 and not out.exists()
    again = _detect(setup, out)
    assert again.returncode == 0, again.stderr[-1500:]
    assert f"{at + 1} parts reused" in again.stderr.replace("\n", " ")
    pd.testing.assert_frame_equal(read_table(out, "detections"), whole)
    assert not list(tmp_path.glob(".*"))  # no lock, no parts, no temporary left


def test_killed_during_the_final_rename_leaves_no_half_file(setup, whole, tmp_path):
    out = tmp_path / "d.parquet"
    killed = _detect(setup, out, "rename", "0")
    assert killed.returncode == -9 and not out.exists()
    again = _detect(setup, out)
    assert again.returncode == 0, again.stderr[-1500:]
    pd.testing.assert_frame_equal(read_table(out, "detections"), whole)


def test_a_decoding_worker_killed_mid_run_is_one_error_and_resumes(tmp_path, monkeypatch):
    """``detect --workers 1``: the worker process SIGKILLs itself on the third frame; the run
    stops with one WorkStopped (the parts finished before it kept: how many depends on the
    loader's prefetch), and the same call again gives the uninterrupted table with no frame
    lost or doubled."""
    import signal

    from signhunter.detect import stage
    from signhunter.detect.config import DetectConfig
    from signhunter.errors import WorkStopped
    from signhunter.io.segments import read_survey

    world_mod.write_world(tmp_path / "w", n_segments=1, n_frames=4)
    survey = read_survey([tmp_path / "w"])
    torch.manual_seed(0)
    model = build_model(world_mod.tiny_config()).eval()
    cfg = DetectConfig(score_threshold=0.0, num_workers=1, chunk_frames=1)
    whole = stage.detect(survey.frames, survey.roots, model, replace(cfg, num_workers=0))
    work = tmp_path / ".d.parquet.parts"
    get = stage.FrameImages.__getitem__
    parent = os.getpid()

    def dying(self, i):
        if i == 2 and os.getpid() != parent:  # in the worker process only
            os.kill(os.getpid(), signal.SIGKILL)
        return get(self, i)

    monkeypatch.setattr(stage.FrameImages, "__getitem__", dying)
    with pytest.raises(WorkStopped, match=r"worker died .* of 4 frames done; run the same"):
        stage.detect(survey.frames, survey.roots, model, cfg, work_dir=work, model_id="m")
    saved = len(list(work.glob("part-*.json")))  # what was finished (the prefetch decides)
    assert saved <= 2
    monkeypatch.setattr(stage.FrameImages, "__getitem__", get)
    again = stage.detect(survey.frames, survey.roots, model, cfg, work_dir=work, model_id="m")
    assert again.summary.reused_chunks == saved
    pd.testing.assert_frame_equal(again.table, whole.table)
