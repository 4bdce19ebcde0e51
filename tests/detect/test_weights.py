from __future__ import annotations

import json
import pickle

import pytest
import torch

from signhunter.detect.weights import CONFIG_FILE, WEIGHTS_FILE, load_model, read_info, save_model
from signhunter.errors import ModelError


def test_save_load_round_trip_gives_identical_outputs(tiny_model, tmp_path):
    save_model(tiny_model, tmp_path / "m", {"command": "signhunter train detector x"})
    loaded, info = load_model(tmp_path / "m")
    assert info.config == tiny_model.config
    assert info.provenance["command"] == "signhunter train detector x"
    image = torch.rand(3, 64, 96)
    for m in (tiny_model, loaded.detector):
        m.score_thresh = 0.0
    with torch.no_grad():
        a, b = tiny_model([image])[0], loaded([image])[0]  # the composed module, one stage
    for key in ("boxes", "scores", "labels", "offsets"):
        assert torch.equal(a[key], b[key])


def test_half_precision_file_is_half_the_size_and_loads(tiny_model, tmp_path):
    save_model(tiny_model, tmp_path / "full")
    save_model(tiny_model, tmp_path / "half", half=True)
    full = (tmp_path / "full" / WEIGHTS_FILE).stat().st_size
    half = (tmp_path / "half" / WEIGHTS_FILE).stat().st_size
    assert half < 0.55 * full
    loaded, _ = load_model(tmp_path / "half")
    assert next(loaded.parameters()).dtype == torch.float32


def test_missing_files_are_named(tiny_model, tmp_path):
    save_model(tiny_model, tmp_path / "m")
    (tmp_path / "m" / CONFIG_FILE).unlink()
    with pytest.raises(ModelError, match="missing config.json"):
        load_model(tmp_path / "m")
    with pytest.raises(ModelError, match="no such model folder"):
        load_model(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelError, match="missing model.safetensors"):
        load_model(tmp_path / "empty")


def _saved_config(model, folder, provenance=None):
    """``model`` saved into ``folder``: its config.json's path and document, to edit."""
    save_model(model, folder, provenance)
    path = folder / CONFIG_FILE
    return path, json.loads(path.read_text())


def test_another_format_version_is_refused(tiny_model, tmp_path):
    path, doc = _saved_config(tiny_model, tmp_path / "m")
    doc["format_version"] = 99
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="model format version 99"):
        read_info(tmp_path / "m")
    doc["format_version"] = 2
    doc["config"]["future_option"] = 3
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="configuration of another version"):
        read_info(tmp_path / "m")


def test_a_folder_in_the_first_format_still_loads(tiny_model, tmp_path):
    """Model folders written by an earlier signhunter (one format name per model) are read."""
    path, doc = _saved_config(tiny_model, tmp_path / "m", {"command": "x"})
    first = {k: doc[k] for k in ("config", "provenance", "signhunter_version")}
    path.write_text(json.dumps(first | {"format": "signhunter-gps-retinanet", "format_version": 1}))
    model, info = load_model(tmp_path / "m")
    assert info.config == tiny_model.config and info.provenance == {"command": "x"}
    path.write_text(json.dumps(first | {"format": "signhunter-gps-retinanet", "format_version": 3}))
    with pytest.raises(ModelError, match="version 3 of 'signhunter-gps-retinanet'"):
        load_model(tmp_path / "m")
    path.write_text(
        json.dumps(first | {"format": "signhunter-crop-classifier", "format_version": 1})
    )
    with pytest.raises(ModelError, match="holds a 'classifier' model, expected a 'detector'"):
        load_model(tmp_path / "m")


def test_pickle_files_are_never_loaded(tiny_model, tmp_path):
    folder = tmp_path / "m"
    folder.mkdir()
    (folder / "model.pth").write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(ModelError, match="a pickle file"):
        load_model(folder)
    with pytest.raises(ModelError, match="a pickle file"):
        load_model(folder / "model.pth")
    # a pickle renamed to model.safetensors is not a safetensors file either
    save_model(tiny_model, tmp_path / "n")
    (tmp_path / "n" / WEIGHTS_FILE).write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(ModelError, match="not a safetensors file"):
        load_model(tmp_path / "n")


def test_weights_of_another_shape_are_refused(tiny_model, tmp_path):
    path, doc = _saved_config(tiny_model, tmp_path / "m")
    doc["config"]["fpn_channels"] = 32
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="weights do not fit the configured network"):
        load_model(tmp_path / "m")


def test_coco_weights_without_network_are_a_one_line_model_error(tmp_path, monkeypatch):
    from signhunter.detect.builders import coco_state_dict

    monkeypatch.setenv("TORCH_HOME", str(tmp_path))  # an empty cache: the download is attempted
    with pytest.raises(ModelError, match="cannot get torchvision's COCO weights") as err:
        coco_state_dict("resnet50_fpn_v2")
    assert "\n" not in str(err.value)
    with pytest.raises(ModelError, match="no COCO weights for backbone 'resnet18_fpn'"):
        coco_state_dict("resnet18_fpn")
