"""Similarity model folders: save, load, and the shipped default.

A folder holds ``model.safetensors`` and ``config.json`` (kind ``similarity`` in signhunter's
one model format, :mod:`signhunter.modelio`: the :class:`SimilarityConfig` with its class list,
and the provenance: the training command, the noise model used and the test percentiles).
Every problem is a one-line :class:`~signhunter.errors.ModelError`.
"""

from __future__ import annotations

from pathlib import Path

from signhunter.errors import ModelError
from signhunter.track.config import SimilarityConfig

KIND = "similarity"
WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.json"


def default_model_dir() -> Path:
    """The shipped default: ``signhunter/weights/similarity/``."""
    from signhunter.weights import shipped

    return shipped("similarity")


def save_similarity(directory, net, provenance: dict | None = None) -> Path:
    """Write the network's weights, then its header, into ``directory``."""
    from signhunter.modelio import write_header, write_weights

    directory = Path(directory)
    write_weights(directory / WEIGHTS_FILE, net.state_dict(), KIND)
    write_header(directory / CONFIG_FILE, KIND, {"config": net.config.to_dict()}, provenance)
    return directory


def load_similarity(directory=None):
    """``(SimilarityNet in eval mode, ModelHeader)``; ``None`` loads the shipped default."""
    from signhunter.modelio import load_weights, read_config
    from signhunter.track.similarity import SimilarityNet

    if directory is None:
        directory = default_model_dir()
        if not (directory / CONFIG_FILE).is_file():
            raise ModelError(
                "no shipped similarity model in this installation; train one with "
                "'signhunter train similarity' and pass --model, or use --method geometric",
                directory,
            )
    directory = Path(directory)
    if not directory.is_dir():
        raise ModelError(f"not a model folder (expected a folder with {CONFIG_FILE})", directory)
    config, header = read_config(directory / CONFIG_FILE, KIND, SimilarityConfig)
    net = load_weights(SimilarityNet(config), directory / WEIGHTS_FILE, "weights")
    return net.eval(), header
