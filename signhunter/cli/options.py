"""Option definitions shared by several commands, their choices read from the registries.

A name option (a condense method, a tracker, a sign filter) lists what its registry holds, so
a new method shows up in every command's help and choices by being registered, and a typo is
answered before any work, in one line, with the valid names (exit 2).
"""

from __future__ import annotations

from collections.abc import Sequence

import typer

from signhunter.cli.common import print_error
from signhunter.errors import unknown_name


def choice_option(
    default: str,
    *flags: str,
    kind: str,
    names: Sequence[str],
    help: str,
    list_names: bool = True,
):
    """A ``typer.Option`` over ``names``, one of them (checked when the command line is
    parsed): ``help``, then (with ``list_names``) the names."""
    names = list(names)
    if list_names and len(names) > 1:
        help = f"{help}: {', '.join(names[:-1])} or {names[-1]}."

    def check(value: str) -> str:
        if value not in names:
            _fail(unknown_name(kind, value, names))
        return value

    return typer.Option(default, *flags, callback=check, autocompletion=lambda: names, help=help)


def condense_method_option(default: str, *flags: str):
    from signhunter.condense.methods import condenser_names

    return choice_option(
        default,
        *flags,
        kind="condense method",
        names=condenser_names(),
        help="How a track becomes one sign",
    )


def tracker_option(default: str, *flags: str):
    from signhunter.track.trackers import TRACKERS

    return choice_option(
        default,
        *flags,
        kind="tracking method",
        names=tuple(TRACKERS),
        help="Association cost (learned: the similarity network)",
    )


def high_score_option(default: float):
    return typer.Option(
        default,
        "--high-score",
        help="Detections scoring under this (det_score x sign_score) start no track and only "
        "continue one in a second pairing; detect with a lower --score-threshold (0: off).",
    )


def sign_filter_option(default: str, *flags: str, help: str):
    from signhunter.condense.config import SIGN_FILTERS

    return choice_option(
        default, *flags, kind="sign filter", names=SIGN_FILTERS, help=help, list_names=False
    )


def required_argument(help: str):
    """A positional argument the command cannot run without (``[required]``, no default)."""
    return typer.Argument(..., help=help, show_default=False)


def out_option(help: str):
    """A trainer's ``--out``: where the model it trains goes (``[required]``)."""
    return typer.Option(..., "--out", help=help)


def stdin_table_argument(table: str):
    """The input table of a pipeline stage: a Parquet file, or standard input by default."""
    return typer.Argument(
        "-", help=f"The {table} table (Parquet); '-' or nothing reads standard input."
    )


def table_output_option(table: str):
    """``-o/--output`` of a command writing one table (standard output when piped)."""
    return typer.Option(
        None,
        "-o",
        "--output",
        help=f"Where to write the {table} table; standard output when it is piped.",
    )


def metrics_output_option():
    """``-o/--output`` of a command scoring a table: its metrics JSON."""
    return typer.Option(None, "-o", "--output", help="metrics JSON; standard output when piped.")


def similarity_model_option(*flags: str):
    return typer.Option(None, *flags, help="Similarity model folder (default: the shipped one).")


def _fail(message) -> None:
    """One red line and exit 2 (a ConfigError's code), as every refused option."""
    print_error(message)
    raise typer.Exit(2)


def _check_threads(value: int | None) -> int | None:
    if value is not None and value < 0:
        _fail(f"--threads {value}: expected a count of CPU threads >= 1 (0: torch's default)")
    return value


def _check_device(value: str) -> str:
    """``cpu``, ``cuda`` or ``cuda:N``; a GPU asked for where torch sees none is refused here,
    before any reading (torch would raise deep inside the first forward pass)."""
    kind, _, index = value.partition(":")
    if kind not in ("cpu", "cuda") or (index and not index.isdigit()) or (kind == "cpu" and index):
        _fail(f"--device {value!r}: expected cpu, cuda or cuda:N")
    if kind == "cuda":
        import torch

        if not torch.cuda.is_available():
            _fail(f"--device {value}: torch sees no CUDA GPU on this machine (use --device cpu)")
        if index and int(index) >= torch.cuda.device_count():
            _fail(f"--device {value}: this machine has {torch.cuda.device_count()} CUDA GPU(s)")
    return value


def threads_option(default: int | None):
    return typer.Option(
        default, "--threads", callback=_check_threads, help="CPU threads for torch (0: default)."
    )


def device_option(default: str):
    return typer.Option(default, "--device", callback=_check_device, help="cpu, cuda or cuda:N.")


# --------------------------------------------------------------------------- video input
# `frames`, and `detect` / `inspect` / `run` given a video: the same options, one panel

VIDEO_PANEL = "Video input (a video among the paths)"


def track_option():
    return typer.Option(
        None,
        "--track",
        help="The video's GPS track: GPX, NMEA (RMC/GGA) or CSV (time, lat, lon[, heading]); "
        "default: VIDEO.gpx / .nmea / .csv beside the video.",
        rich_help_panel=VIDEO_PANEL,
    )


def frames_dir_option():
    return typer.Option(
        None,
        "--frames-dir",
        help="Where the video's sampled frames go (reused while the video, track and sampling "
        "are unchanged); default: VIDEO.frames/ beside the video.",
        rich_help_panel=VIDEO_PANEL,
    )


def every_s_option():
    return typer.Option(
        None,
        "--every-s",
        help="Sample a frame every this many seconds of video (default 1, the paper's rate).",
        rich_help_panel=VIDEO_PANEL,
    )


def every_m_option():
    return typer.Option(
        None,
        "--every-m",
        help="Sample a frame every this many metres of travel instead.",
        rich_help_panel=VIDEO_PANEL,
    )


def time_offset_option():
    return typer.Option(
        0.0,
        "--time-offset",
        help="Seconds added to the video's clock to match the GPS (camera clock off).",
        rich_help_panel=VIDEO_PANEL,
    )


# ------------------------------------------------------------------ detect's options, shared
# `detect` and `run` (and `inspect` the paths): one definition each

SEGMENTS_HELP = (
    "Segment folders (ARTS v2 or geotagged JPEGs), frames tables, videos (with their GPS "
    "track), or folders holding them; a folder on object storage as a URI (s3://, gs://, "
    "abfs://, hdfs://, file://) is staged into --stage-dir first."
)


def stage_dir_option():
    return typer.Option(
        None,
        "--stage-dir",
        help="Where survey folders given as URIs are copied (incrementally: unchanged files "
        "are kept) before they are read; default: the cache (~/.cache/signhunter/stage). On a "
        "Ray cluster of several nodes, a folder every node mounts.",
    )


def segment_paths_argument(extra_help: str = ""):
    return required_argument(SEGMENTS_HELP + extra_help)


def detector_option():
    return typer.Option(
        None,
        "--model",
        help="Detector model folder (model.safetensors + config.json; a class-agnostic detector "
        "also classifier.safetensors + classifier.json); default: the shipped detector.",
    )


def score_threshold_option(default: float):
    return typer.Option(default, "--score-threshold", help="Keep detections scoring at least this.")


def transform_option(default: str):
    return typer.Option(
        default, "--transform", help="Offset to position: spherical (paper) or geodesic."
    )


def offsets_option(default: str):
    return typer.Option(
        default,
        "--offsets",
        help="Camera-frame offsets from the GPS subnet (network), the size prior of the model's "
        "range.json (size), both fused by inverse variance (fused), or auto (fused when the "
        "model has a range.json).",
    )


def workers_option(default: int):
    return typer.Option(default, "--workers", help="Image-decoding processes.")


def radius_option(default: float):
    return typer.Option(
        default, "--radius", help="A prediction within this many metres of a truth sign is a TP."
    )


def camera_option():
    return typer.Option(
        None,
        "--camera",
        help="The survey's camera as a JSON file (width, height, fx or hfov_deg, cx, cy, "
        "distortion k1 k2 p1 p2 [k3], mount_height_m; docs/inputs.md). Default: --hfov, else "
        "the photos' EXIF focal length, else the trained camera (65 degrees across the width).",
        dir_okay=False,
    )


def hfov_option():
    return typer.Option(
        None,
        "--hfov",
        help="The camera's horizontal field of view in degrees across the frame width (a "
        "centred pinhole without distortion), instead of --camera.",
    )


def runtime_option(default: str):
    return typer.Option(
        default,
        "--runtime",
        help="What runs the network's dense part: auto (openvino on the CPU where it is "
        "installed, else torch), torch, onnx, openvino or onnx-int8 (the last three use the "
        "export of signhunter export-model, else one made once into the cache).",
    )


def precision_option(default: str):
    return typer.Option(
        default,
        "--precision",
        help="The torch runtime's arithmetic: fp32, or mixed precision: fp16 (a GPU) or bf16 "
        "(a GPU or the CPU). Another precision than fp32 makes --runtime auto torch.",
    )


def detect_config(
    score_threshold, transform, offsets, workers, device, threads, runtime, camera, hfov, **more
):
    """The checked :class:`~signhunter.detect.config.DetectConfig` of the options above, as
    ``detect`` and ``run`` take them (``more``: the fields of ``detect``'s own options)."""
    from signhunter.detect.config import DetectConfig

    return DetectConfig(
        score_threshold=score_threshold,
        transform=transform,
        offsets=offsets,
        num_workers=workers,
        device=device,
        threads=threads,
        runtime=runtime,
        camera_file=None if camera is None else str(camera),
        hfov_deg=hfov,
        **more,
    ).validate()


# ------------------------------------------------------------- the engine (detect and run)
# `--engine ray` and its settings (signhunter.engines; docs/scale.md): one panel

ENGINE_PANEL = "Engine (where the work runs)"


def engine_option():
    from signhunter.engines import ENGINES

    return choice_option(
        "local",
        "--engine",
        kind="engine",
        names=ENGINES,
        help="Where detection (and run's tracking and condensing) runs: this process, or a Ray "
        "cluster (the optional extra: pip install 'signhunter[ray]'; docs/scale.md)",
    )


def engine_options():
    """``--address``, ``--actors``, ``--actor-device``, ``--actor-threads`` (in that order)."""
    return (
        typer.Option(
            None,
            "--address",
            help="--engine ray: the cluster's head (HOST:PORT, ray://HOST:PORT or auto); "
            "default: a private cluster on this machine for the run.",
            rich_help_panel=ENGINE_PANEL,
        ),
        typer.Option(
            None,
            "--actors",
            min=1,
            help="--engine ray: detection actors, each holding one model (default: the "
            "cluster's CPUs / --actor-threads, or its GPUs).",
            rich_help_panel=ENGINE_PANEL,
        ),
        typer.Option(
            "cpu",
            "--actor-device",
            help="--engine ray: cpu or cuda (one GPU per actor).",
            rich_help_panel=ENGINE_PANEL,
        ),
        typer.Option(
            1,
            "--actor-threads",
            min=1,
            help="--engine ray: torch threads (and Ray CPUs) per actor; the tables equal the "
            "local engine's byte for byte at the same thread count (--threads).",
            rich_help_panel=ENGINE_PANEL,
        ),
    )


def engine_config(name: str, address, actors, actor_device: str, actor_threads: int):
    """The :class:`~signhunter.engines.EngineConfig` of the engine options (checked)."""
    from signhunter.engines import EngineConfig

    return EngineConfig(name, address, actors, actor_device, actor_threads)
