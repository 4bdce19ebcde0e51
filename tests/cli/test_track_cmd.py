from __future__ import annotations

import cv2
import numpy as np
import pytest
from track_helpers import two_signs
from typer.testing import CliRunner

from signhunter.cli.app import build_app
from signhunter.tables import read_table, write_table


@pytest.fixture
def scene(tmp_path):
    seg = tmp_path / "data" / "s"
    (seg / "JPEGImages").mkdir(parents=True)
    for f in range(3):
        cv2.imwrite(
            str(seg / "JPEGImages" / f"{f:06d}.jpg"), np.full((1080, 1920, 3), 90, np.uint8)
        )
    det = tmp_path / "dets.parquet"
    write_table(two_signs(), det, "detections", metadata={"segments": {"s": str(seg)}})
    return tmp_path, det


def run(args, input=None):
    return CliRunner().invoke(build_app(), args, input=input)


def test_track_geometric_file(scene):
    tmp, det = scene
    r = run(["track", str(det), "-o", str(tmp / "tracks.parquet"), "--method", "geometric"])
    assert r.exit_code == 0, r.output
    t = read_table(tmp / "tracks.parquet", "tracks")
    assert list(t["track_id"]) == [0, 1, 0, 1, 0, 1]
    assert t.attrs["signhunter"]["track"]["method"] == "geometric"
    assert t.attrs["signhunter"]["segments"]["s"].endswith("s")
    assert "2 tracks" in r.output


def test_track_assembly_and_stitch_options_reach_the_stage(scene):
    tmp, det = scene
    # sign A missed in frame 1 and the tracker not allowed to wait: two pieces of A
    df = read_table(det, "detections")
    gap = tmp / "gap.parquet"
    meta = df.attrs["signhunter"]
    write_table(df[~((df["frame"] == 1) & (df["label"] == "R1-1"))], gap, "detections", meta)
    base = ["track", str(gap), "--method", "geometric", "--max-gap", "0"]
    motion = ["--motion-weight", "0.5", "--motion-support", "4", "--no-parallax-gate"]
    r = run(
        [*base, "-o", str(tmp / "a.parquet"), "--no-assemblies", "--stitch-radius", "0", *motion]
    )
    assert r.exit_code == 0, r.output
    t = read_table(tmp / "a.parquet", "tracks")
    assert t["track_id"].nunique() == 3 and "0 pieces joined" in r.output
    assert t.attrs["signhunter"]["track"] | {"model": None} == {
        "method": "geometric",
        "cutoff": 0.7,
        "max_gap": 0,
        "assemblies": False,
        "stitch_radius_m": 0.0,
        "stitch_gap": 10,
        "motion_weight": 0.5,
        "motion_support": 4,
        "parallax_gate": False,
        "high_score": 0.0,
        "low_cutoff": 0.7,
        "low_backward": True,
        "model": None,
    }
    r = run([*base, "-o", str(tmp / "b.parquet")])  # default: stitched back into one
    assert r.exit_code == 0, r.output
    assert read_table(tmp / "b.parquet", "tracks")["track_id"].nunique() == 2
    assert "1 piece joined" in r.output
    r = run([*base, "-o", str(tmp / "c.parquet"), "--stitch-gap", "-1"])
    assert r.exit_code != 0 and "stitch_gap must be >= 0" in r.output
    r = run([*base, "-o", str(tmp / "d.parquet"), "--motion-support", "1"])
    assert r.exit_code != 0 and "motion_support must be >= 2" in r.output


def test_track_low_detections_options_reach_the_stage(scene):
    tmp, det = scene
    df = read_table(det, "detections")
    df.loc[(df["frame"] == 1) & (df["label"] == "R1-1"), "score"] = 0.4  # A's middle box: low
    df.loc[(df["frame"] == 0) & (df["label"] == "W1-1"), "score"] = 0.3  # B's first box: low
    low = tmp / "low.parquet"
    write_table(df, low, "detections", df.attrs["signhunter"])
    base = ["track", str(low), "--method", "geometric", "--high-score", "0.5"]
    r = run([*base, "-o", str(tmp / "a.parquet"), "--no-low-backward"])
    assert r.exit_code == 0, r.output
    t = read_table(tmp / "a.parquet", "tracks")
    assert len(t) == 5 and list(t["low"]) == [False, True, False, False, False]
    assert "1 low detection(s) under 0.5 joined no track" in r.output
    meta = t.attrs["signhunter"]["track"]
    assert (meta["high_score"], meta["low_cutoff"], meta["low_backward"]) == (0.5, 0.7, False)
    r = run([*base, "-o", str(tmp / "b.parquet")])  # B's first box carried back into B
    assert r.exit_code == 0, r.output
    t = read_table(tmp / "b.parquet", "tracks")
    assert len(t) == 6 and t["track_id"].nunique() == 2 and "low detection" not in r.output
    r = run([*base, "-o", str(tmp / "c.parquet"), "--low-cutoff", "1.5"])
    assert r.exit_code != 0 and "low_cutoff must be in [0, 1]" in r.output


def test_track_learned_from_stdin_with_a_missing_image(scene, tmp_path):
    import torch

    from signhunter.track.config import SimilarityConfig
    from signhunter.track.similarity import SimilarityNet
    from signhunter.track.weights import save_similarity

    tmp, det = scene
    torch.manual_seed(0)
    save_similarity(tmp / "model", SimilarityNet(SimilarityConfig(classes=("R1-1", "W1-1"))))
    (tmp / "data" / "s" / "JPEGImages" / "000001.jpg").unlink()
    r = run(
        [
            "track",
            "-",
            "-o",
            str(tmp / "t.parquet"),
            "--model",
            str(tmp / "model"),
            "--cutoff",
            "1.0",
        ],
        input=det.read_bytes(),
    )
    assert r.exit_code == 0, r.output
    assert "1 image(s) unreadable" in r.output and "000001.jpg" in r.output
    assert len(read_table(tmp / "t.parquet", "tracks")) == 6


def test_data_option_overrides_metadata(scene):
    import torch

    from signhunter.track.config import SimilarityConfig
    from signhunter.track.similarity import SimilarityNet
    from signhunter.track.weights import save_similarity

    tmp, _ = scene
    det = tmp / "nometa.parquet"
    write_table(two_signs(), det, "detections")
    torch.manual_seed(0)
    save_similarity(tmp / "model", SimilarityNet(SimilarityConfig(classes=("R1-1",))))
    r = run(["track", str(det), "-o", str(tmp / "t.parquet"), "--model", str(tmp / "model")])
    assert r.exit_code == 2 and "--data" in r.output
    r = run(
        [
            "track",
            str(det),
            "-o",
            str(tmp / "t.parquet"),
            "--model",
            str(tmp / "model"),
            "--data",
            str(tmp / "data"),
        ]
    )
    assert r.exit_code == 0, r.output
    assert "unreadable" not in r.output


def test_wrong_table_is_one_line_error(scene, tmp_path):
    tmp, _ = scene
    signs = tmp / "signs.parquet"
    write_table(
        two_signs()[["segment", "label", "lat", "lon"]].assign(
            sign_id=0, score=1.0, n_detections=1, first_frame=0, last_frame=0, method="x"
        ),
        signs,
        "signs",
    )
    r = run(["track", str(signs), "-o", str(tmp / "t.parquet"), "--method", "geometric"])
    assert r.exit_code == 1
    assert (
        "missing columns" in r.output and "detection_id" in r.output and "'signs' table" in r.output
    )
    assert "Traceback" not in r.output


def test_unknown_method_and_empty_table(scene):
    tmp, det = scene
    r = run(["track", str(det), "-o", str(tmp / "t.parquet"), "--method", "kalman"])
    assert r.exit_code == 2 and "expected one of geometric, iou, learned" in r.output
    from signhunter.tables import empty_frame

    write_table(empty_frame("detections"), tmp / "empty.parquet", "detections")
    r = run(["track", str(tmp / "empty.parquet"), "-o", str(tmp / "t.parquet"), "--method", "iou"])
    assert r.exit_code == 0, r.output
    assert len(read_table(tmp / "t.parquet", "tracks")) == 0


@pytest.mark.slow
def test_train_similarity_then_track_synthetic(tmp_path):
    data = tmp_path / "synth"
    r = run(
        ["synth", str(data), "--segments", "3", "--frames", "6", "--size", "480x270", "--seed", "4"]
    )
    assert r.exit_code == 0, r.output
    model = tmp_path / "model"
    r = run(
        [
            "train",
            "similarity",
            str(data),
            "--out",
            str(model),
            "--epochs",
            "1",
            "--copies",
            "1",
            "--threads",
            "1",
        ]
    )
    assert r.exit_code == 0, r.output
    assert "test error percentiles: 50%" in r.output
    import json

    doc = json.loads((model / "config.json").read_text())
    assert doc["kind"] == "similarity" and set(doc["provenance"]["percentiles"]) == {
        "50",
        "75",
        "90",
        "95",
        "97",
        "98",
        "99",
    }
    assert (model / "noise.json").is_file()
    # oracle detections of the same data through track with the trained model
    import numpy as np

    from signhunter.io.segments import read_survey
    from signhunter.track.noise import apply_noise, default_noise

    survey = read_survey([data])
    dets = apply_noise(survey.annotations, default_noise(), np.random.default_rng(0))
    write_table(
        dets.drop(columns=["sign_id"]),
        tmp_path / "d.parquet",
        "detections",
        metadata={"segments": {k: str(v) for k, v in survey.roots.items()}},
    )
    r = run(
        [
            "track",
            str(tmp_path / "d.parquet"),
            "-o",
            str(tmp_path / "t.parquet"),
            "--model",
            str(model),
        ]
    )
    assert r.exit_code == 0, r.output
    assert len(read_table(tmp_path / "t.parquet", "tracks")) == len(dets)


def test_train_similarity_bad_noise_file(tmp_path):
    (tmp_path / "n.json").write_text("not json")
    data = tmp_path / "synth"
    run(["synth", str(data), "--segments", "1", "--frames", "2", "--size", "320x180"])
    r = run(
        [
            "train",
            "similarity",
            str(data),
            "--out",
            str(tmp_path / "m"),
            "--noise",
            str(tmp_path / "n.json"),
        ]
    )
    assert r.exit_code == 1 and "not a noise model JSON" in r.output


def test_train_similarity_noise_iou_must_be_an_overlap(tmp_path):
    r = run(
        ["train", "similarity", str(tmp_path), "--out", str(tmp_path / "m"), "--noise-iou", "1.5"]
    )
    assert r.exit_code == 2 and "--noise-iou 1.5: expected 0 < IoU < 1" in r.output


def test_a_detector_folder_given_as_the_similarity_model_is_named(scene):
    from signhunter.detect.weights import default_model_dir

    tmp, det = scene
    r = run(["track", str(det), "-o", str(tmp / "t.parquet"), "--model", str(default_model_dir())])
    assert r.exit_code == 1 and "None" not in r.output
    assert "holds a 'detector' model, expected a 'similarity' model" in r.output


@pytest.mark.parametrize(
    ("change", "says"),
    [
        ("duplicate", "detection_id values repeat (first: "),
        ("no-segment", "segment is null in 1 row(s)"),
    ],
)
def test_bad_detections_name_the_file(scene, change, says):
    tmp, det = scene
    df = read_table(det, "detections")
    if change == "duplicate":
        df.loc[1, "detection_id"] = df.loc[0, "detection_id"]
    else:
        df["segment"] = df["segment"].astype(object)
        df.loc[0, "segment"] = None
    bad = tmp / "bad.parquet"
    write_table(df, bad, "detections")
    r = run(["track", str(bad), "-o", str(tmp / "t.parquet"), "--method", "iou"])
    assert r.exit_code != 0 and says in r.output and f"{bad}:" in r.output
    assert "<detections>" not in r.output and len(r.output.strip().splitlines()) == 1
