from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from signhunter.errors import ModelError
from signhunter.track.config import SimilarityConfig
from signhunter.track.features import N_PAIR_FEATURES, crop, snapshot
from signhunter.track.similarity import SimilarityNet
from signhunter.track.weights import load_similarity, save_similarity


def batch(cfg, n=5):
    g = torch.Generator().manual_seed(0)
    return (
        torch.randn(n, N_PAIR_FEATURES, generator=g),
        torch.randint(0, cfg.vocabulary, (n,), generator=g),
        torch.randint(0, cfg.vocabulary, (n,), generator=g),
        torch.randint(0, 255, (n, 32, 32, 3), generator=g, dtype=torch.uint8),
        torch.randint(0, 255, (n, 32, 32, 3), generator=g, dtype=torch.uint8),
        torch.rand(n, cfg.snapshot_channels, 10, 10, generator=g),
        torch.rand(n, cfg.snapshot_channels, 10, 10, generator=g),
    )


def test_forward_shapes_and_range():
    cfg = SimilarityConfig(classes=("A", "B", "C"))
    net = SimilarityNet(cfg).eval()
    x = batch(cfg)
    out = net(*x)
    assert out.shape == (5,) and bool(((out >= 0) & (out <= 1)).all())
    assert net.encode_crops(x[3]).shape == (5, 32)  # the paper's 32 crop features
    assert net.encode_snapshots(x[5]).shape == (5, 8)  # and 8 snapshot features
    assert net.embedding.weight.shape == (3 + 1, 50)  # classes + unknown, embedding of 50


def test_weights_round_trip(tmp_path):
    cfg = SimilarityConfig(classes=("A", "B"))
    torch.manual_seed(1)
    net = SimilarityNet(cfg).eval()
    save_similarity(tmp_path / "m", net, provenance={"note": "x"})
    back, header = load_similarity(tmp_path / "m")
    assert back.config == cfg and header.provenance["note"] == "x"
    assert json.loads((tmp_path / "m" / "config.json").read_text())["format"] == "signhunter-model"
    x = batch(cfg)
    assert torch.equal(net(*x), back(*x))


def test_bad_model_folders(tmp_path):
    with pytest.raises(ModelError, match="not a model folder"):
        load_similarity(tmp_path / "nope")
    net = SimilarityNet(SimilarityConfig(classes=("A",)))
    d = save_similarity(tmp_path / "m", net)
    doc = json.loads((d / "config.json").read_text())
    (d / "config.json").write_text(json.dumps(doc | {"kind": "detector"}))
    with pytest.raises(ModelError, match="'detector' model"):
        load_similarity(d)
    (d / "config.json").write_text(json.dumps(doc | {"format_version": 99}))
    with pytest.raises(ModelError, match="version 99"):
        load_similarity(d)
    (d / "config.json").write_text(json.dumps(doc))
    (d / "model.safetensors").write_bytes(b"not tensors")
    with pytest.raises(ModelError, match="not a safetensors file"):
        load_similarity(d)
    doc["config"]["classes"] = ["A", "B"]  # another vocabulary: the tensors do not fit
    save_similarity(d, net)
    (d / "config.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="do not fit"):
        load_similarity(d)


def test_crop_is_bilinear_resize_of_the_box():
    img = np.zeros((100, 200, 3), np.uint8)
    img[10:20, 30:50] = (255, 0, 0)
    c = crop(img, (30, 10, 50, 20))
    assert c.shape == (32, 32, 3) and (c[..., 0] == 255).all() and (c[..., 1] == 0).all()
    assert not crop(img, (300, 10, 400, 20)).any()  # outside the image: zeros


def test_snapshot_cells_and_depth():
    from track_helpers import two_signs

    from signhunter.track.features import det_arrays

    df = two_signs(frames=(0,))  # boxes centred at (310, 110) and (105, 105) of 1920x1080
    d = det_arrays(df, ("R1-1", "W1-1"))
    snap = snapshot(d, 3, 10, 50.0)
    assert snap.shape == (1 + 3 + 2, 10, 10) and snap[0].sum() == 2
    assert snap[0, 1, 1] == 1 and snap[0, 0, 0] == 1  # row = cy*10//1080, col = cx*10//1920
    assert snap[1, 1, 1] == 1 and snap[2, 0, 0] == 1  # class channels
    assert snap[-2, 1, 1] == pytest.approx(40.0 / 50.0, abs=1e-4)  # forward 40 m / 50
    assert snap[-1, 0, 0] == pytest.approx(6.0 / 50.0, abs=1e-4)  # 6 m left / 50


def test_stack_ranks_order_an_assembly_top_down():
    from signhunter.track.features import stack_ranks

    box = np.array(
        [
            [100, 140, 120, 160],  # lower sign of a post
            [101, 118, 121, 138],  # upper sign of the same post
            [500, 140, 520, 160],  # another sign, alone
            [100, 140, 120, 160],  # the lower sign again, in another frame: alone there
        ],
        np.float32,
    )
    rank, size = stack_ranks(box, np.array([0, 0, 0, 1]))
    assert list(rank) == [1, 0, 0, 0] and list(size) == [2, 2, 1, 1]


def test_shipped_default_loads_and_scores_pairs():
    net, header = load_similarity(None)
    assert header.kind == "similarity" and len(net.config.classes) > 50
    assert set(header.provenance["percentiles"]) == {"50", "75", "90", "95", "97", "98", "99"}
    x = batch(net.config, n=3)
    out = net(*x)
    assert out.shape == (3,) and bool(((out >= 0) & (out <= 1)).all())
