from __future__ import annotations

import numpy as np
import pytest
import torch
from track_scene import loader, make_world

from signhunter.track.config import SimilarityConfig, SimilarityTrainConfig
from signhunter.track.noise import default_noise
from signhunter.track.train import (
    PERCENTILES,
    _batch_tensors,
    build_pair_data,
    corrupted_copies,
    error_percentiles,
    train_similarity,
)


def test_error_percentiles_are_of_absolute_error():
    pred = np.linspace(0, 1, 101)
    y = np.zeros(101)
    p = error_percentiles(pred, y)
    assert (
        list(p) == list(PERCENTILES) and p[50] == pytest.approx(0.5) and p[90] == pytest.approx(0.9)
    )


@pytest.mark.slow
def test_a_few_steps_reduce_the_loss():
    ann, images = make_world(2, 6, 5, seed=5)
    model = SimilarityConfig(classes=tuple(sorted(set(ann["label"]))))
    train = SimilarityTrainConfig(copies=1)
    rng = np.random.default_rng(0)
    dets = corrupted_copies(ann, default_noise(), 1, rng, model.classes)
    data, skipped = build_pair_data(dets, loader(images), model, train, rng)
    assert not skipped and len(data.y) > 50
    from signhunter.track.similarity import SimilarityNet

    torch.manual_seed(0)
    net = SimilarityNet(model)
    opt = torch.optim.Adam(net.parameters(), lr=0.01)
    rows = np.arange(len(data.y))
    x, y = _batch_tensors(data, rows), torch.from_numpy(data.y)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    with torch.no_grad():
        before = float(loss_fn(net.logits(*x), y))
    for _ in range(15):
        loss = loss_fn(net.logits(*x), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        assert float(loss_fn(net.logits(*x), y)) < 0.7 * before


@pytest.mark.slow
def test_train_similarity_end_to_end_tiny():
    ann, images = make_world(3, 8, 6, seed=2)
    images.pop(("seg1", "JPEGImages/000003.jpg"))
    cfg = SimilarityTrainConfig(epochs=2, batch_size=64, copies=1)
    res = train_similarity(ann, loader(images), default_noise(), cfg)
    assert list(res.percentiles) == list(PERCENTILES)
    assert all(0 <= v <= 1 for v in res.percentiles.values())
    assert len(res.skipped_images) == 1 and "000003" in res.skipped_images[0]
    assert res.counts["test"] > 0 and res.counts["val"] > 0 and len(res.history) == 2
    assert res.net.config.classes == tuple(sorted(set(ann["label"])))
