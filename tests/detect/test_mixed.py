"""Training on mixed supervision: box-only frames mask the GPS term, ignore boxes take anchors
out of the loss, sources are mixed by weight, box-only sets split in blocks."""

from __future__ import annotations

from pathlib import Path

import detect_world as world_mod
import numpy as np
import pandas as pd
import pytest
import torch

from signhunter.detect.builders import build_model
from signhunter.detect.data import FrameSample, TrainViews, view_tensors
from signhunter.detect.split import cut_blocks, split_sources, unboxed_regions


def _model():
    torch.manual_seed(0)
    return build_model(world_mod.tiny_config()).train()


def _batch(offsets):
    torch.manual_seed(1)
    images = [torch.rand(5, 64, 64) for _ in range(2)]
    targets = [
        {
            "boxes": torch.tensor([[10.0, 10.0, 26.0, 26.0]]),
            "labels": torch.tensor([0]),
            "offsets": torch.tensor([offsets]),
        }
        for _ in range(2)
    ]
    return images, targets


def _gps_grads(model):
    return [p.grad for n, p in model.named_parameters() if n.startswith("head.gps_head")]


def test_a_box_only_batch_leaves_the_gps_subnet_gradients_at_zero():
    model = _model()
    images, targets = _batch([float("nan"), float("nan")])
    losses = model(images, targets)
    assert set(losses) == {"classification", "bbox_regression", "gps"}
    assert float(losses["gps"].detach()) == 0.0
    sum(losses.values()).backward()
    grads = _gps_grads(model)
    assert grads and all(g is not None and float(g.abs().max()) == 0.0 for g in grads)
    # the box and class terms still train the shared parts
    box_grad = model.head.regression_head.bbox_reg.weight.grad
    assert float(box_grad.abs().max()) > 0.0


def test_a_batch_with_positions_does_train_the_gps_subnet():
    model = _model()
    images, targets = _batch([12.0, -3.0])
    losses = model(images, targets)
    assert float(losses["gps"]) > 0.0
    sum(losses.values()).backward()
    assert any(float(g.abs().max()) > 0.0 for g in _gps_grads(model))


def test_a_masked_annotation_beside_a_placed_one_adds_nothing_to_the_gps_term():
    model = _model()
    images, targets = _batch([12.0, -3.0])
    one = model(images, targets)["gps"]
    far = torch.tensor([[40.0, 40.0, 56.0, 56.0]])
    for t in targets:
        t["boxes"] = torch.cat([t["boxes"], far])
        t["labels"] = torch.tensor([0, 0])
        t["offsets"] = torch.cat([t["offsets"], torch.full((1, 2), float("nan"))])
    both = model(images, targets)["gps"]
    assert torch.isfinite(both)
    assert float(both) == pytest.approx(float(one), rel=1e-5)


def test_anchors_on_an_ignore_box_leave_the_classification_loss():
    model = _model()
    images, targets = _batch([12.0, -3.0])
    plain = model(images, targets)
    # an unboxed sign elsewhere: without the ignore box its anchors are background
    for t in targets:
        t["ignore"] = torch.tensor([[36.0, 36.0, 52.0, 52.0]])
    ignored = model(images, targets)
    assert float(ignored["classification"]) < float(plain["classification"])
    assert float(ignored["bbox_regression"]) == pytest.approx(float(plain["bbox_regression"]))


def _sample(i, box_only):
    offsets = np.full((1, 2), np.nan if box_only else 10.0, np.float32)
    return FrameSample(
        "s",
        f"{i}.jpg",
        f"{i}.jpg",
        200,
        100,
        np.array([[50, 40, 70, 60]], np.float32),
        np.zeros(1, np.int64),
        offsets,
        ignore=np.array([[120, 40, 140, 60]], np.float32),
    )


def test_views_draw_sources_by_weight_and_rescale_only_box_only_frames():
    samples = [_sample(0, False), _sample(1, True)]
    views = TrainViews(
        samples,
        100,
        4,
        (64, 64),
        0.8,
        True,
        0.0,
        0,
        sources=[(np.array([0]), 1.0), (np.array([1]), 3.0)],
        scale_range=(0.5, 2.0),
    )
    drawn = [views.view(i) for i in range(400)]
    share = np.mean([v.index == 1 for v in drawn])
    assert share == pytest.approx(3 / (1 + 3), abs=0.06)
    assert all(v.scale == 1.0 for v in drawn if v.index == 0)  # metres stay true
    scales = [v.scale for v in drawn if v.index == 1]
    assert min(scales) >= 0.5 and max(scales) <= 2.0 and np.std(scales) > 0.1


def test_a_rescaled_view_scales_boxes_and_ignore_boxes_alike():
    from signhunter.detect.data import View

    s = _sample(1, True)
    img, t = view_tensors(
        s, View(0, 40, 30, 120, 40, False, 0, 0.5), np.zeros((100, 200, 3), np.uint8)
    )
    assert tuple(img.shape) == (5, 20, 60)
    assert t["boxes"].tolist() == [
        [(50 - 40) * 0.5, (40 - 30) * 0.5, (70 - 40) * 0.5, (60 - 30) * 0.5]
    ]
    assert t["ignore"].tolist() == [[(120 - 40) * 0.5, 5.0, (140 - 40) * 0.5, 15.0]]
    assert torch.isnan(t["offsets"]).all()


def _box_only_tables(n=120):
    frames = pd.DataFrame(
        {
            "segment": "g",
            "image": [f"{i}.jpg" for i in range(n)],
            "frame": range(n),
            "camera_lat": np.nan,
            "camera_lon": np.nan,
            "camera_heading": np.nan,
            "width": 100,
            "height": 80,
        }
    )
    ann = frames.iloc[::3].assign(sign_id="x", label="a", x1=1.0, y1=1.0, x2=9.0, y2=9.0)
    return frames, ann


def test_box_only_sets_are_cut_in_blocks_of_consecutive_frames():
    frames, ann = _box_only_tables()
    f, a, roots = cut_blocks(frames, ann, {"g": Path("/data/g")}, 50)
    assert f["segment"].tolist() == ["g#000"] * 50 + ["g#001"] * 50 + ["g#002"] * 20
    assert a["segment"].tolist() == [f["segment"][i] for i in range(0, 120, 3)]
    assert roots["g#001"] == Path("/data/g")


def test_each_source_gives_its_own_share_to_test():
    frames, ann = _box_only_tables(500)
    split = split_sources(frames, ann, {"g": Path(".")}, [("g", ["g"], 1.0)], 0.2, 50.0, 0, 50)
    assert len(split.test[0]) == 2 and len(split.train[0]) == 8  # 2 of 10 blocks: 20 %
    assert not set(split.train[0]) & set(split.test[0])


def test_unboxed_regions_are_confident_detections_that_overlap_no_box():
    frames, ann = _box_only_tables(3)
    dets = pd.DataFrame(
        {
            "segment": "g",
            "image": ["0.jpg", "0.jpg", "1.jpg", "1.jpg"],
            "x1": [1.0, 50.0, 50.0, 60.0],
            "y1": [1.0, 50.0, 50.0, 60.0],
            "x2": [9.0, 70.0, 70.0, 80.0],
            "y2": [9.0, 70.0, 70.0, 80.0],
            "score": [0.9, 0.8, 0.4, 0.7],
        }
    )
    ign = unboxed_regions(dets, ann, frames, 0.5)
    # the first lies on the annotated box, the third scores under the cut
    assert ign[["image", "x1"]].values.tolist() == [["0.jpg", 50.0], ["1.jpg", 60.0]]
    assert ign["ignore"].all()
    # a two-stage table: a sign of no known class has a low class score, so the cut is on
    # det_score x sign_score ("a sign is here"), not on score (x the class probability)
    two = dets.assign(det_score=[0.9, 0.9, 0.9, 0.6], sign_score=[1.0, 0.9, 0.5, 0.9])
    two["score"] = two["det_score"] * two["sign_score"] * 0.1
    ign = unboxed_regions(two, ann, frames, 0.5)
    assert ign[["image", "x1"]].values.tolist() == [["0.jpg", 50.0], ["1.jpg", 60.0]]
