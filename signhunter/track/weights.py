"""Similarity model folders: save, load, and the shipped default.

A folder holds ``model.safetensors`` and ``config.json`` (kind ``"similarity"``, format version
:data:`FORMAT_VERSION`, the :class:`SimilarityConfig` with its class list, and ``extra``: the
training command, the noise model used and the test percentiles). Read and written through
:mod:`signhunter.modelio`; every problem is a :class:`~signhunter.errors.ModelError`.
"""

from __future__ import annotations

from pathlib import Path

from signhunter.errors import ConfigError, ModelError
from signhunter.track.config import SimilarityConfig

KIND = "similarity"
FORMAT_VERSION = 1


def default_model_dir() -> Path:
    """The shipped default: ``signhunter/weights/similarity/``."""
    from signhunter.weights import shipped

    return shipped("similarity")


def save_similarity(directory, net, extra: dict | None = None) -> Path:
    from signhunter.modelio import save_model

    return save_model(
        directory, net.state_dict(), net.config.to_dict(), KIND, FORMAT_VERSION, extra=extra
    )


def load_similarity(directory=None):
    """``(SimilarityNet in eval mode, config document)``; ``None`` loads the shipped default."""
    from signhunter.modelio import load_into, load_state
    from signhunter.track.similarity import SimilarityNet

    if directory is None:
        directory = default_model_dir()
        if not (directory / "config.json").is_file():
            raise ModelError(
                "no shipped similarity model in this installation; train one with "
                "'signhunter train similarity' and pass --model, or use --method geometric",
                directory,
            )
    state, doc = load_state(directory, KIND, FORMAT_VERSION)
    try:
        config = SimilarityConfig.from_dict(doc["config"])
    except (TypeError, ValueError, ConfigError) as err:
        raise ModelError(f"bad similarity config ({err})", directory) from None
    net = SimilarityNet(config)
    load_into(net, state, directory)
    net.eval()
    return net, doc
