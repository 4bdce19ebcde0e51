"""Fixtures of the detector's tests over the tiny world of ``detect_world`` (tests/helpers)."""

from __future__ import annotations

import pytest
from detect_world import tiny_config, write_world


@pytest.fixture(scope="session")
def world(tmp_path_factory):
    """(root folder, Survey) of 2 segments x 6 frames."""
    from signhunter.io.segments import read_survey

    root = tmp_path_factory.mktemp("world")
    write_world(root)
    return root, read_survey([root])


@pytest.fixture()
def tiny_model():
    import torch

    from signhunter.detect.builders import build_model

    torch.manual_seed(0)
    return build_model(tiny_config()).eval()
