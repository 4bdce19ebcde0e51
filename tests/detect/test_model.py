from __future__ import annotations

import dataclasses

import detect_world as world_mod
import pytest
import torch

tiny_config = world_mod.tiny_config


def _target():
    return {
        "boxes": torch.tensor([[20.0, 16.0, 44.0, 40.0]]),
        "labels": torch.tensor([1]),
        "offsets": torch.tensor([[12.0, -3.0]]),
    }


def test_train_mode_returns_the_three_named_finite_losses(tiny_model):
    tiny_model.train()
    losses = tiny_model([torch.rand(3, 64, 96)], [_target()])
    assert set(losses) == {"classification", "bbox_regression", "gps"}
    assert all(torch.isfinite(v) for v in losses.values())
    # an image without signs: only the classification term has anything to learn
    empty = {
        "boxes": torch.zeros(0, 4),
        "labels": torch.zeros(0, dtype=torch.int64),
        "offsets": torch.zeros(0, 2),
    }
    losses = tiny_model([torch.rand(3, 64, 96)], [empty])
    assert float(losses["gps"].detach()) == 0.0
    assert float(losses["bbox_regression"].detach()) == 0.0


def test_eval_mode_returns_offsets_with_each_detection(tiny_model):
    tiny_model.score_thresh = 0.0  # random weights score about 0.01: keep them all
    with torch.no_grad():
        out = tiny_model([torch.rand(3, 64, 96), torch.rand(3, 80, 64)])
    assert len(out) == 2
    for d in out:
        assert set(d) == {"boxes", "scores", "labels", "offsets"}
        assert d["offsets"].shape == (len(d["boxes"]), 2) and len(d["boxes"]) > 0


def test_gps_head_has_the_box_heads_shape_with_two_outputs_per_anchor(tiny_model):
    head = tiny_model.head
    a = tiny_model.config.num_anchors
    assert head.regression_head.bbox_reg.out_channels == 4 * a
    assert head.gps_head.gps_reg.out_channels == 2 * a
    assert len(head.gps_head.conv) == len(head.regression_head.conv) == 1
    # the GPS tower's first conv takes the features plus the two coordinate channels
    assert head.gps_head.conv[0][0].in_channels == head.channels + 2


def test_a_few_steps_on_one_image_reduce_the_loss():
    from signhunter.detect.builders import build_model

    torch.manual_seed(0)
    model = build_model(tiny_config()).train()
    image = torch.rand(3, 64, 96)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    totals = []
    for _ in range(12):
        losses = model([image], [_target()])
        total = sum(losses.values())
        opt.zero_grad()
        total.backward()
        opt.step()
        totals.append(float(total.detach()))
    assert totals[-1] < 0.7 * totals[0]


def test_offsets_targets_do_not_change_with_the_resize():
    from signhunter.detect.model import FixedScaleTransform

    image, target = torch.rand(5, 64, 96), _target()
    for scale in (0.5, 2.0):
        tr = FixedScaleTransform(scale)
        batch, targets = tr([image], [target])
        assert batch.image_sizes[0] == (int(64 * scale), int(96 * scale))
        assert torch.equal(targets[0]["offsets"], target["offsets"])  # metres stay metres
        assert torch.allclose(targets[0]["boxes"], target["boxes"] * scale)


def test_boxes_follow_the_image_size_and_offsets_do_not():
    from signhunter.detect.builders import build_model

    torch.manual_seed(0)
    config = tiny_config()
    a = build_model(config).eval()
    b = build_model(dataclasses.replace(config, input_scale=0.5)).eval()
    b.load_state_dict(a.state_dict())
    for m in (a, b):
        m.score_thresh = 0.0
    image = torch.rand(3, 64, 96)
    # the same frame at twice the resolution: b's 0.5 resize gives the network a's exact input
    big = image.repeat_interleave(2, dim=1).repeat_interleave(2, dim=2)
    with torch.no_grad():
        da, db = a([image])[0], b([big])[0]
    assert len(da["boxes"]) == len(db["boxes"]) > 0
    assert torch.allclose(db["boxes"], 2 * da["boxes"], atol=1e-3)
    assert torch.allclose(db["offsets"], da["offsets"], atol=1e-4)


def test_coordinate_channels_of_a_crop_continue_the_full_frames():
    from signhunter.detect.model import GPSRetinaNet, coordinate_channels

    full = GPSRetinaNet.with_coordinates(torch.rand(3, 40, 60))[3:]
    crop = coordinate_channels(10, 20, 30, 12, 60, 40)
    assert torch.allclose(crop, full[:, 12:22, 30:50])
    assert float(full[0, 0, 0]) == pytest.approx((0.5 / 60) * 2 - 1)


def test_bad_configurations_are_named():
    from signhunter.detect.config import preset
    from signhunter.errors import ConfigError

    with pytest.raises(ConfigError, match="anchor_sizes has 2 entries for 3 levels"):
        tiny_config(anchor_sizes=(8, 16)).validate()
    with pytest.raises(ConfigError, match="expected one of"):
        tiny_config(backbone_norm="layer").validate()
    with pytest.raises(ConfigError, match="expected one of default, paper"):
        preset("huge")
    paper = preset("paper")
    assert (
        paper.backbone,
        paper.fpn_channels,
        paper.num_anchors,
        paper.head_convs,
        paper.loss,
    ) == ("resnet50_fpn_v2", 256, 9, 4, "fle")


def test_unknown_backbone_is_named():
    from signhunter.detect.builders import build_model
    from signhunter.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown backbone 'vgg'"):
        build_model(tiny_config(backbone="vgg"))
