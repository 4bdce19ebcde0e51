"""The per-segment work of the ray engine, run here without Ray: every frame in exactly one
job, in the local engine's batches, and the merged per-segment results equal to the local
tables (detections, tracks with their ids renumbered, signs with their posts)."""

from __future__ import annotations

import detect_world as world_mod
import pandas as pd
import pytest
import torch

from signhunter.detect.builders import build_model
from signhunter.detect.camera_offsets import detect_setup, offsets_function
from signhunter.detect.config import DetectConfig
from signhunter.engines import EngineConfig, engine_by_name
from signhunter.engines import segment_work as sw
from signhunter.errors import ConfigError

# 4-frame chunks, 2-frame batches over 3-frame segments: batches straddle segments; random
# weights score about 0.012, so this cut keeps some 20 boxes a frame
CFG = DetectConfig(score_threshold=0.0125, num_workers=0, chunk_frames=4, batch_size=2)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    from signhunter.io.segments import read_survey

    root = tmp_path_factory.mktemp("segwork")
    world_mod.write_world(root / "w", n_segments=3, n_frames=3)
    torch.manual_seed(0)
    return read_survey([root / "w"]), build_model(world_mod.tiny_config()).eval()


def test_every_frame_is_in_one_job_with_its_local_batch(setup):
    survey, _ = setup
    jobs = sw.plan_jobs(survey.frames, CFG)
    assert [(j.start, j.stop) for j in jobs] == [(0, 3), (3, 6), (6, 9)]
    batches = sw.local_batches(9, 4, 2)
    assert batches == [[0, 1], [2, 3], [4, 5], [6, 7], [8]]
    for job in jobs:  # each own frame sits in exactly the batch the local engine gives it
        for i in range(job.start, job.stop):
            assert [b for b in job.batches if i in b] == [tuple(b) for b in batches if i in b]


def test_jobs_run_here_give_the_local_table(setup):
    from signhunter.detect.sign_detector import as_sign_detector
    from signhunter.detect.stage import detect, finish

    survey, model = setup
    model = as_sign_detector(model)
    local = detect(survey.frames, survey.roots, model, CFG).table
    config, cameras = detect_setup(survey.frames, survey.roots, model, CFG)
    frames = survey.frames.reset_index(drop=True)
    paths = [str(survey.roots[s] / im) for s, im in zip(frames.segment, frames.image, strict=True)]
    saved, model.detector.score_thresh = model.detector.score_thresh, config.score_threshold
    parts = []
    for job in sw.plan_jobs(frames, config):
        offsets_of = offsets_function(config, model.range_model, cameras)
        part, skipped = sw.run_job(model, None, sw.job_rows(frames, paths, job), config, offsets_of)
        assert not skipped
        parts.append(sw.from_bytes(sw.to_bytes(part)))  # as an actor sends it
    model.detector.score_thresh = saved
    table = finish(pd.concat(parts, ignore_index=True), config.transform)
    assert len(table) > 0
    pd.testing.assert_frame_equal(table, local)


def test_per_segment_tracks_and_signs_merge_to_the_local_tables(setup):
    from signhunter.condense.stage import condense
    from signhunter.detect.stage import detect
    from signhunter.track.config import TrackConfig
    from signhunter.track.stage import track

    survey, model = setup
    dets = detect(survey.frames, survey.roots, model, CFG).table
    cfg = TrackConfig(method="geometric")
    whole = track(dets, cfg)
    per = [(r.table, r.summary) for r in (track(s, cfg) for _, s in sw.split_segments(dets))]
    tracks, summary = sw.merge_tracks(per, whole.summary.method, 0.0)
    pd.testing.assert_frame_equal(tracks, whole.table)
    assert summary.tracks == whole.summary.tracks
    signs = condense(whole.table)
    parts = [condense(s) for _, s in sw.split_segments(whole.table)]
    merged, csum = sw.merge_signs(parts, signs_config())
    pd.testing.assert_frame_equal(merged, signs.table)
    assert csum == signs.summary


def signs_config():
    from signhunter.condense.config import CondenseConfig

    return CondenseConfig()


def test_an_unknown_engine_names_the_engines():
    with pytest.raises(ConfigError, match="unknown engine 'spark': expected one of local, ray"):
        engine_by_name("spark")
    with pytest.raises(ConfigError, match="--actors 0"):
        EngineConfig("ray", actors=0)
