"""``signhunter export-model``: a detector's dense part to ONNX or OpenVINO, for ``detect
--runtime onnx|openvino|onnx-int8`` (:mod:`signhunter.detect.export_dense`)."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, set_torch_threads, stderr_console
from signhunter.cli.options import required_argument, threads_option
from signhunter.detect.export_dense import FORMATS


def register(app: typer.Typer) -> None:
    app.command("export-model")(export_model_command)


@handle_errors
def export_model_command(
    model_dir: Path = required_argument("Model folder (model.safetensors + config.json)."),
    fmt: str = typer.Option("onnx", "--format", help=f"Export format: {' or '.join(FORMATS)}."),
    output: Path | None = typer.Option(
        None,
        "-o",
        "--output",
        help="Folder to write the export into; default: the model folder, where detect "
        "--runtime finds it.",
    ),
    int8: bool = typer.Option(
        False,
        "--int8",
        help="ONNX only: also write the int8 post-training quantization (dense-int8.onnx, "
        "for --runtime onnx-int8), calibrated on --calibration frames.",
    ),
    calibration: list[Path] = typer.Option(
        [],
        "--calibration",
        help="With --int8: segment folders or folders of images to calibrate on (default: a "
        "small synthetic world made on the fly).",
    ),
    frames: int = typer.Option(8, "--calibration-frames", help="With --int8: frames used."),
    threads: int | None = threads_option(None),
) -> None:
    """Export a detector's network to ONNX or OpenVINO for detect --runtime.

    The dense part (backbone, FPN, the three subnets) goes into the model folder as dense.onnx
    or dense.xml + dense.bin beside a JSON header naming the weights' sha256; anchors, NMS, the
    crop classifier and the offsets stay in torch.
    """
    from signhunter.detect.export_dense import FILES, export_dense, header_path
    from signhunter.detect.runtime import detector_of
    from signhunter.detect.weights import WEIGHTS_FILE, load_model
    from signhunter.errors import ConfigError
    from signhunter.modelio import sha256_of

    if fmt not in FORMATS:
        raise ConfigError(f"unknown export format {fmt!r}: expected one of {', '.join(FORMATS)}")
    if int8 and fmt != "onnx":
        raise ConfigError("--int8 quantizes the ONNX export: give --format onnx")
    set_torch_threads(threads)
    model, info = load_model(model_dir)
    detector = detector_of(model)
    sha = sha256_of(Path(info.path) / WEIGHTS_FILE)
    out = Path(output) if output is not None else Path(info.path)
    console = stderr_console()
    written = [export_dense(detector, sha, out, fmt)]
    if int8:
        from signhunter.detect.quantize import quantize_export

        written.append(quantize_export(detector, sha, out, sources=calibration, n_frames=frames))
    for path in written:
        extra = [path.with_suffix(".bin")] if path.name == FILES["openvino"] else []
        names = ", ".join(p.name for p in [path, *extra, header_path(path)])
        console.print(f"export-model: {names} -> {out} (weights sha256 {sha[:12]})")
