from __future__ import annotations

import hashlib
import json
import pickle
from dataclasses import replace
from pathlib import Path

import detect_world as world_mod
import numpy as np
import pandas as pd
import pytest
import torch

from signhunter import tables
from signhunter.detect.classifier import (
    BACKGROUND,
    CONFIG_FILE,
    WEIGHTS_FILE,
    ClassifierConfig,
    CropClassifier,
    classify,
    crop_squares,
    crops_from_image,
    load_classifier,
    save_classifier,
)
from signhunter.detect.config import AGNOSTIC, ClassifierTrainConfig, DetectConfig
from signhunter.detect.model import GPSRetinaNet
from signhunter.detect.sign_detector import SignDetector
from signhunter.detect.weights import load_detector
from signhunter.errors import ModelError
from signhunter.synth.renderers import catalogue_renderers

TINY = ClassifierConfig(classes=world_mod.CLASSES, crop_px=16, widths=(8, 16))
FAST = ClassifierTrainConfig(
    epochs=15, batch_size=16, test_fraction=0.3, renders_per_class=0, distractors_per_kind=2
)
TRAINED = (*world_mod.CLASSES, BACKGROUND)  # the classes of TINY and the background


def test_crop_square_is_centred_with_context():
    sq = crop_squares(np.array([[10.0, 20.0, 30.0, 60.0]]), context=0.25)
    side = 40 * (1 + 2 * 0.25)  # max(w, h) = 40
    assert np.allclose(sq, [[20 - side / 2, 40 - side / 2, 20 + side / 2, 40 + side / 2]])
    # a degenerate box still gets a 1 px window
    tiny = crop_squares(np.array([[5.0, 5.0, 5.0, 5.0]]), context=0.15)
    assert np.allclose(tiny[0, 2:] - tiny[0, :2], 1.0)


def test_crops_hold_the_box_and_are_black_outside_the_frame():
    img = np.full((60, 80, 3), 100, np.uint8)
    img[20:40, 30:50] = (250, 0, 0)  # a 20x20 red box
    cfg = ClassifierConfig(classes=("a",), crop_px=30, context=0.25)
    boxes = np.array(
        [
            [30.0, 20.0, 50.0, 40.0],  # inside
            [-10.0, -10.0, 10.0, 10.0],  # centred on the top-left corner
            [70.0, 50.0, 70.5, 51.0],  # half a pixel wide: still a crop
        ]
    )
    crops = crops_from_image(img, boxes, cfg)
    assert crops.shape == (3, 3, 30, 30) and crops.dtype == torch.float32
    assert torch.isfinite(crops).all() and crops.min() >= 0 and crops.max() <= 1
    # the box fills the middle 1 / 1.5 of its crop: 20 px of the 30 px crop
    assert torch.allclose(crops[0, :, 15, 15], torch.tensor([250, 0, 0]) / 255.0, atol=1e-6)
    assert torch.allclose(crops[0, :, 1, 1], torch.tensor([100, 100, 100]) / 255.0, atol=1e-6)
    # corner box: the window (-15, -15)..(15, 15); the quarter outside the frame is black,
    # the quarter inside is the grey background
    assert crops[1, :, :12, :12].abs().max() == 0
    assert torch.allclose(crops[1, :, 18:, 18:], torch.full((3, 12, 12), 100 / 255.0))
    # the same crops from a (3, H, W) float tensor
    chw = torch.from_numpy(img).permute(2, 0, 1).float() / 255.0
    assert torch.allclose(crops_from_image(chw, boxes, cfg), crops, atol=1e-6)
    assert crops_from_image(img, np.zeros((0, 4)), cfg).shape == (0, 3, 30, 30)


def test_classify_gives_labels_class_and_sign_probabilities():
    model = CropClassifier(ClassifierConfig(classes=tuple(f"c{i}" for i in range(100))))
    crops = torch.rand(16, 3, 40, 40)
    labels, probs, sign = classify(model, crops)
    assert labels.shape == (16,) and probs.dtype == np.float32
    assert ((probs > 0) & (probs <= 1)).all() and (labels < 100).all()
    assert (sign == 1).all()  # no background class: every crop is a sign


def test_a_crops_scores_do_not_depend_on_the_crops_beside_it():
    """The classifier runs on chunks of CLASSIFY_CHUNK crops whatever their number, so a crop
    scores the same alone, among a few, or after a frame's worth of others (a CPU library's
    kernels for 1-6 crops and for 16 differ in the last bits)."""
    from signhunter.detect.classifier import CLASSIFY_CHUNK, classify_and_refine

    torch.manual_seed(0)
    model = CropClassifier(ClassifierConfig(classes=("a", "b", BACKGROUND), box_head=True))
    crops = torch.rand(2 * CLASSIFY_CHUNK + 3, 3, 40, 40)
    whole = classify_and_refine(model, crops)
    for start, stop in ((0, 1), (0, 5), (3, 9), (CLASSIFY_CHUNK - 1, 2 * CLASSIFY_CHUNK + 3)):
        part = classify_and_refine(model, crops[start:stop])
        for a, b in zip(part, whole, strict=True):
            np.testing.assert_array_equal(a, b[start:stop])


def test_the_background_class_is_never_the_label_and_vetoes_by_its_mass():
    classes = ("a", "b", BACKGROUND)
    model = CropClassifier(ClassifierConfig(classes=classes))
    with torch.no_grad():  # logits from the bias alone: softmax (1, 2, 5) / 8
        model.fc.weight.zero_()
        model.fc.bias.copy_(torch.log(torch.tensor([1.0, 2.0, 5.0])))
    labels, probs, sign = classify(model, torch.rand(3, 3, 40, 40))
    assert (labels == 1).all()  # "b": the background, though most likely, is never a label
    np.testing.assert_allclose(sign, 1 - 5 / 8, rtol=1e-5)
    np.testing.assert_allclose(probs, (2 / 8) / (1 - 5 / 8), rtol=1e-5)  # p(b | a sign)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny classifier trained on the tiny world's three coloured squares (3 segments)."""
    from signhunter.detect.train_classifier import train_classifier
    from signhunter.io.segments import read_survey

    root = tmp_path_factory.mktemp("clf_world")
    world_mod.write_world(root, n_segments=3, n_frames=6)
    survey = read_survey([root])
    out = tmp_path_factory.mktemp("clf_model")
    torch.set_num_threads(1)
    result = train_classifier(
        survey.frames, survey.annotations, survey.roots, out, TINY, FAST, command="cmd x",
        renderers=catalogue_renderers(),
    )  # fmt: skip
    return survey, out, result


def test_a_tiny_classifier_learns_the_coloured_squares_on_the_detectors_split(trained):
    from signhunter.detect.split import split_segments

    survey, out, result = trained
    train, test = split_segments(survey.frames, FAST.test_fraction, FAST.split_radius_m, FAST.seed)
    assert (result.train_segments, result.test_segments) == (train, test) and test
    test_ann = survey.annotations[survey.annotations["segment"].isin(test)]
    assert result.n_test == len(test_ann)
    assert result.n_train == len(survey.annotations) - len(test_ann)
    assert result.accuracy >= 0.9  # chance is about 1 / 3
    assert set(result.per_class) == set(test_ann["label"])
    assert sum(r["n"] for r in result.per_class.values()) == result.n_test
    # the background: one random patch a training frame, 2 look-alikes of each kind, no mined
    from signhunter.synth.distractors import DISTRACTORS

    n_frames = (
        survey.annotations[survey.annotations["segment"].isin(train)]
        .groupby(["segment", "image"])
        .ngroups
    )  # a patch from each annotated frame, decoded anyway
    assert result.n_negatives == {
        "patches": n_frames,
        "look-alikes": 2 * len(DISTRACTORS),
        "mined": 0,
    }
    assert result.sign_retention >= 0.9 and result.background_rejection is None
    doc = json.loads((out / CONFIG_FILE).read_text())
    assert doc["provenance"]["command"] == "cmd x"
    assert doc["provenance"]["test_segments"] == test
    assert doc["provenance"]["metrics"]["test_accuracy"] == result.accuracy


def test_weights_round_trip_gives_identical_outputs(trained, tmp_path):
    _, out, _ = trained
    model, info = load_classifier(out)
    assert info.config.classes == TRAINED and not model.training
    save_classifier(model, tmp_path, {"command": "again"})
    again, _ = load_classifier(tmp_path)
    crops = torch.rand(5, 3, 16, 16)
    with torch.no_grad():
        assert torch.equal(model(crops), again(crops))


def test_a_broken_classifier_folder_is_a_one_line_model_error(trained, tmp_path):
    import shutil

    _, out, _ = trained
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    (bad / WEIGHTS_FILE).write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(ModelError, match="not a safetensors file") as err:
        load_classifier(bad)
    assert "\n" not in str(err.value)
    (bad / WEIGHTS_FILE).unlink()
    with pytest.raises(ModelError, match=f"missing {WEIGHTS_FILE}"):
        load_classifier(bad)
    shutil.copy(out / WEIGHTS_FILE, bad / WEIGHTS_FILE)
    doc = json.loads((bad / CONFIG_FILE).read_text())
    (bad / CONFIG_FILE).write_text(json.dumps(dict(doc, format_version=7)))
    with pytest.raises(ModelError, match="model format version 7"):
        load_classifier(bad)
    (bad / CONFIG_FILE).write_text(json.dumps(dict(doc, config=dict(doc["config"], future=1))))
    with pytest.raises(ModelError, match="configuration of another version"):
        load_classifier(bad)
    (bad / CONFIG_FILE).write_text(
        json.dumps(dict(doc, config=dict(doc["config"], widths=[8, 32])))
    )
    with pytest.raises(ModelError, match="classifier weights do not fit the configured network"):
        load_classifier(bad)
    (bad / CONFIG_FILE).write_text("{not json")
    with pytest.raises(ModelError, match="not valid JSON"):
        load_classifier(bad)


def _agnostic_folder(tmp_path, classifier_dir=None):
    from signhunter.detect.builders import build_model
    from signhunter.detect.weights import save_model

    torch.manual_seed(0)
    detector = build_model(world_mod.tiny_config(classes=AGNOSTIC)).eval()
    folder = tmp_path / "two_stage"
    save_model(detector, folder)
    if classifier_dir is not None:
        for name in (WEIGHTS_FILE, CONFIG_FILE):
            (folder / name).write_bytes((classifier_dir / name).read_bytes())
    return folder


def test_an_agnostic_detector_needs_its_classifier(tmp_path):
    from signhunter.detect.weights import load_model

    folder = _agnostic_folder(tmp_path)
    with pytest.raises(ModelError, match="train it with signhunter train classifier") as err:
        load_model(folder)
    assert "\n" not in str(err.value)
    model, info = load_detector(folder)  # training checkpoints: the detector alone
    assert isinstance(model, GPSRetinaNet) and info.classifier is None


def test_two_stage_detect_labels_with_the_classifier_and_multiplies_the_scores(trained, tmp_path):
    from signhunter.detect.stage import detect
    from signhunter.detect.weights import load_model, model_fingerprint

    survey, clf_dir, _ = trained
    folder = _agnostic_folder(tmp_path, clf_dir)
    model, info = load_model(folder)
    classifier = model.classifier
    assert isinstance(model, SignDetector) and model.two_stage
    assert classifier is not None and info.classifier.config.classes == TRAINED
    assert model.classes == TRAINED and model.config.classes == AGNOSTIC
    # one module of the two parts: each part's weights under its own prefix
    keys = set(model.state_dict())
    assert keys == {f"detector.{k}" for k in model.detector.state_dict()} | {
        f"classifier.{k}" for k in classifier.state_dict()
    }
    frames = survey.frames.iloc[:4]
    cfg = DetectConfig(score_threshold=0.0, num_workers=0, chunk_frames=2)  # random weights
    df = detect(frames, survey.roots, model, cfg).table
    assert len(df) > 0 and set(df["label"]) <= set(world_mod.CLASSES)
    sign = df["det_score"] * df["sign_score"]
    assert np.allclose(df["score"], sign * df["class_score"], rtol=1e-5)
    assert (df["class_score"] > 0).all() and (df["class_score"] <= 1).all()
    assert (df["sign_score"] > 0).all() and (df["sign_score"] < 1).all()  # it has a background
    # the threshold cuts "a sign is here" (detector x classifier's sign), not the product
    cut = float(np.median(sign))
    kept = detect(frames, survey.roots, model, replace(cfg, score_threshold=cut)).table
    kept_sign = kept["det_score"] * kept["sign_score"]
    assert len(kept) == int((sign >= cut - 1e-7).sum()) and (kept_sign >= cut - 1e-6).all()
    assert (kept["score"] < cut).any()  # products under the cut stay: the sign is there
    # the extra columns survive the table round trip
    tables.write_table(df, tmp_path / "d.parquet", "detections")
    back = tables.read_table(tmp_path / "d.parquet", "detections")
    assert {"det_score", "class_score", "sign_score"} <= set(back.columns)
    # the single-stage detector of the same folder: its own labels, no extra columns
    alone, _ = load_detector(folder)
    plain = detect(frames, survey.roots, alone, cfg).table
    assert set(plain["label"]) == {"sign"} and "det_score" not in plain.columns
    assert np.allclose(np.sort(plain["score"]), np.sort(df["det_score"]), atol=1e-6)
    # the classifier's own verdict on the first frame's detector boxes, recomputed here: its
    # labels and scores, and the box head's boxes in place of the detector's
    from signhunter.detect.classifier import classify_and_refine, refined_boxes
    from signhunter.io.images import read_image

    name = frames["image"].iloc[0]
    img = read_image(Path(survey.roots[frames["segment"].iloc[0]]) / name)
    raw = plain[plain["image"] == name][["x1", "y1", "x2", "y2"]].to_numpy(np.float64)
    idx, prob, sign_p, rel = classify_and_refine(classifier, crops_from_image(img, raw, TINY))
    assert rel is not None and rel.shape == (len(raw), 4)
    new = refined_boxes(raw, rel, TINY.context)
    new[:, [0, 2]] = new[:, [0, 2]].clip(0, img.shape[1])
    new[:, [1, 3]] = new[:, [1, 3]].clip(0, img.shape[0])
    first = df[df["image"] == name]

    # paired by place: both sorted by the refined box's corners
    o = np.lexsort(np.round(new[:, ::-1].T, 2))
    g = np.lexsort(np.round(first[["x1", "y1", "x2", "y2"]].to_numpy(np.float64)[:, ::-1].T, 2))
    assert list(first["label"].iloc[g]) == [world_mod.CLASSES[i] for i in idx[o]]
    np.testing.assert_allclose(first[["x1", "y1", "x2", "y2"]].to_numpy()[g], new[o], atol=1e-3)
    np.testing.assert_allclose(first["class_score"].to_numpy()[g], prob[o], atol=1e-5)
    np.testing.assert_allclose(first["sign_score"].to_numpy()[g], sign_p[o], atol=1e-5)
    # the model id covers the classifier; a detector that names classes is its weights' sha256
    fp = model_fingerprint(folder)
    weights_sha = hashlib.sha256((folder / "model.safetensors").read_bytes()).hexdigest()
    assert fp != weights_sha
    doc = json.loads((folder / CONFIG_FILE).read_text())
    doc["provenance"]["note"] = "retrained"
    (folder / CONFIG_FILE).write_text(json.dumps(doc))
    assert model_fingerprint(folder) != fp


def test_rendered_catalogue_faces_fill_a_canvas_as_an_annotated_box_does():
    from signhunter.detect.classifier_crops import CANVAS, render_canvases

    p = round(TINY.crop_px * CANVAS)
    backgrounds = np.full((2, 3, p, p), 90, np.uint8)
    classes = ("R1-1", "not-a-catalogue-code", "W1-1")
    r = render_canvases(
        catalogue_renderers(), classes, backgrounds, 3, TINY, np.random.default_rng(0)
    )
    assert r.pixels.shape == (6, 3, p, p) and list(r.labels) == [0, 0, 0, 2, 2, 2]
    assert r.names == ["R1-1"] * 3 + ["W1-1"] * 3
    box_px = p / CANVAS / (1 + 2 * TINY.context)  # the box's longer side in a canvas
    longer = r.box_wh.max(axis=1)
    assert ((longer >= 0.9 * box_px - 1) & (longer <= 1.1 * box_px + 1)).all()
    # the face covers the canvas centre; the corners are the background
    assert (r.pixels[:, :, p // 2, p // 2] != 90).any(axis=1).all()
    assert (r.pixels[:, :, 0, 0] == 90).all()


def test_training_with_rendered_faces_covers_the_catalogue(trained, tmp_path):
    from signhunter.detect.train_classifier import train_classifier
    from signhunter.synth.catalogue import class_codes

    survey, _, _ = trained
    fast = replace(FAST, epochs=1, renders_per_class=1)
    drawn = catalogue_renderers()
    r = train_classifier(survey.frames, survey.annotations, survey.roots, tmp_path,
                         replace(TINY, classes=()), fast, renderers=drawn)  # fmt: skip
    assert r.classes == (*sorted(set(class_codes()) | set(world_mod.CLASSES)), BACKGROUND)
    assert r.n_rendered == len(class_codes()) and r.n_test_unseen == 0


def test_mined_false_positives_train_the_background_and_score_its_rejection(trained, tmp_path):
    from signhunter.detect.classifier_crops import negative_boxes
    from signhunter.detect.train_classifier import train_classifier

    survey, _, _ = trained
    ann = survey.annotations
    # "detections": every sign's box (true positives) and a box of the same size in the sky
    # above it (a false positive), in every annotated frame
    sky = ann.assign(y1=1.0, y2=1.0 + (ann["y2"] - ann["y1"]), score=0.3)
    dets = pd.concat([ann.assign(score=0.9), sky], ignore_index=True)
    neg = negative_boxes(dets, ann, 0.1, 10_000)
    assert (neg["label"] == BACKGROUND).all() and (neg["score"] == 0.3).all()
    overlapping = sky["y2"] > ann["y1"]  # a sky box that still touches its sign is no negative
    assert len(neg) <= len(sky) and len(neg) >= int((~overlapping).sum()) - 1
    assert len(negative_boxes(dets, ann, 0.1, 5)) == 5  # the limit keeps the highest scores
    r = train_classifier(survey.frames, ann, survey.roots, tmp_path, TINY,
                         replace(FAST, epochs=3), negatives=dets)  # fmt: skip
    train_n = neg["segment"].isin(r.train_segments).sum()
    assert r.n_negatives["mined"] == train_n > 0
    assert r.background_rejection is not None and 0.0 <= r.background_rejection <= 1.0
    doc = json.loads((tmp_path / CONFIG_FILE).read_text())["provenance"]["metrics"]
    assert doc["n_test_negatives"] == int(neg["segment"].isin(r.test_segments).sum()) > 0


def test_refined_boxes_read_the_shares_of_the_crop_square():
    from signhunter.detect.classifier import refined_boxes
    from signhunter.detect.classifier_augment import box_targets

    box = np.array([[10.0, 20.0, 30.0, 60.0]])
    side = 40 * (1 + 2 * 0.15)  # the crop square: max(w, h) with the context, centre (20, 40)
    x0, y0 = 20 - side / 2, 40 - side / 2
    shares = np.array([[(10 - x0) / side, (20 - y0) / side, (30 - x0) / side, (60 - y0) / side]])
    np.testing.assert_allclose(refined_boxes(box, shares, 0.15), box)
    # the training targets are the same shares: a canvas of side P with the box at its centre
    # and the crop window of the box's own square
    p = 100.0
    win = np.array([[p / 2 - side / 2, p / 2 - side / 2, p / 2 + side / 2, p / 2 + side / 2]])
    t = box_targets(win, np.array([[20.0, 40.0]]), p)
    np.testing.assert_allclose(t, shares)
    # a degenerate share never gives a box under 1 px
    flat = refined_boxes(box, np.array([[0.5, 0.5, 0.5, 0.5]]), 0.15)
    assert (flat[:, 2] - flat[:, 0] >= 1).all() and (flat[:, 3] - flat[:, 1] >= 1).all()
