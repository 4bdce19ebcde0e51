from __future__ import annotations

import json

import detect_world as world_mod
import pytest
import torch
from safetensors.torch import load_file

from signhunter.detect.config import TrainConfig
from signhunter.detect.train import train_detector

TC = TrainConfig(
    steps=4,
    batch_size=2,
    crop=(96, 96),
    checkpoint_every=2,
    warmup_steps=1,
    test_fraction=0.5,
    eval_frames=3,
)


class Stop(Exception):
    pass


@pytest.mark.slow
def test_training_writes_a_model_and_a_resumed_run_equals_an_uninterrupted_one(world, tmp_path):
    _, survey = world
    mc = world_mod.tiny_config(classes=())
    whole = train_detector(
        survey.frames,
        survey.annotations,
        survey.roots,
        tmp_path / "a",
        mc,
        TC,
        command="signhunter train detector W",
    )
    assert whole.train_segments and whole.test_segments
    assert not set(whole.train_segments) & set(whole.test_segments)
    doc = json.loads((tmp_path / "a" / "config.json").read_text())
    assert doc["config"]["classes"] == sorted(
        set(
            survey.annotations.loc[
                survey.annotations["segment"].isin(whole.train_segments), "label"
            ]
        )
    )
    assert doc["provenance"]["command"] == "signhunter train detector W"
    assert "map50" in doc["provenance"]["test_figures"]

    def stop(step, total, losses):
        if step == 2:
            raise Stop

    with pytest.raises(Stop):
        train_detector(
            survey.frames, survey.annotations, survey.roots, tmp_path / "b", mc, TC, on_step=stop
        )
    resumed = train_detector(
        survey.frames, survey.annotations, survey.roots, tmp_path / "b", mc, TC
    )
    assert resumed.resumed_from == 2
    a = load_file(str(tmp_path / "a" / "model.safetensors"))
    b = load_file(str(tmp_path / "b" / "model.safetensors"))
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.slow
def test_a_checkpoint_of_another_run_is_not_resumed(world, tmp_path):
    from signhunter.errors import ConfigError

    _, survey = world
    mc = world_mod.tiny_config(classes=())
    one = TrainConfig(steps=2, batch_size=1, crop=(64, 64), checkpoint_every=1, test_fraction=0.0)
    train_detector(survey.frames, survey.annotations, survey.roots, tmp_path, mc, one)
    with pytest.raises(ConfigError, match="checkpoint of another training run"):
        train_detector(
            survey.frames,
            survey.annotations,
            survey.roots,
            tmp_path,
            mc,
            TrainConfig(steps=2, batch_size=1, crop=(64, 64), lr=5e-4, test_fraction=0.0),
        )
