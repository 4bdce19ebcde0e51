"""Command-line calls the command tests share: a synthetic world, detect, and a tiny detector
trained through the CLI (one architecture and one training call; each test file gives its own
steps, classes and extras)."""

from __future__ import annotations

from typer.testing import CliRunner

from signhunter.cli.app import build_app

# the smallest detector `train detector` makes: 16 FPN channels, one conv a subnet, 64x64 crops,
# one view a step, one thread
TINY_DETECTOR = [
    "--fpn-channels", "16", "--head-convs", "1", "--crop", "64x64", "--batch-size", "1",
    "--threads", "1",
]  # fmt: skip


def train_detector(out, *args):
    """``signhunter train detector ARGS --out OUT`` with the tiny architecture: the result."""
    argv = ["train", "detector", *map(str, args), "--out", str(out), *TINY_DETECTOR]
    return CliRunner().invoke(build_app(), argv)


def trained_detector(root, *options):
    """``(model folder, output)`` of a tiny detector trained on ``root`` into ROOT_model beside
    it, the training asserted to succeed."""
    model = root.parent / (root.name + "_model")
    result = train_detector(model, root, *options)
    assert result.exit_code == 0, result.output
    return model, result.output


def synth_world(out, *options):
    """``signhunter synth OUT OPTIONS``, asserted to succeed: the result."""
    result = CliRunner().invoke(build_app(), ["synth", str(out), *map(str, options)])
    assert result.exit_code == 0, result.output
    return result


def detect(paths, out, model, *options):
    """``signhunter detect PATHS -o OUT --model MODEL OPTIONS``, the images decoded in this
    process (``--workers 0``): the result."""
    argv = ["detect", str(paths), "-o", str(out), "--model", str(model), "--workers", "0"]
    return CliRunner().invoke(build_app(), [*argv, *map(str, options)])
