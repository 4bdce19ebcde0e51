"""``signhunter synth``: write a synthetic world of ARTS v2 segments with truth beside them."""

from __future__ import annotations

from pathlib import Path

import typer

from signhunter.cli.common import handle_errors, progress, stderr_console
from signhunter.cli.options import required_argument
from signhunter.synth.config import DEFAULTS, ENVIRONMENT_CHOICES


def register(app: typer.Typer) -> None:
    app.command("synth")(synth_command)


@handle_errors
def synth_command(
    out: Path = required_argument("Folder to write (must be new or empty)."),
    segments: int = typer.Option(DEFAULTS.segments, "--segments", help="Road segments."),
    frames: int = typer.Option(DEFAULTS.frames, "--frames", help="Frames per segment (1 fps)."),
    seed: int = typer.Option(DEFAULTS.seed, "--seed", help="Random seed: same seed, same bytes."),
    years: int = typer.Option(
        DEFAULTS.years,
        "--years",
        help="Surveys of the same roads, one a year, with a changed inventory (OUT/<year>/...).",
    ),
    size: str = typer.Option(
        f"{DEFAULTS.width}x{DEFAULTS.height}", "--size", help="Image size WIDTHxHEIGHT."
    ),
    environment: str = typer.Option(
        DEFAULTS.environment,
        "--environment",
        help=f"One of {', '.join(ENVIRONMENT_CHOICES)} (mixed: each segment drawn from the three).",
    ),
    jpeg_quality: int = typer.Option(
        DEFAULTS.jpeg_quality, "--jpeg-quality", help="JPEG quality 1-100."
    ),
    hfov: float = typer.Option(
        DEFAULTS.hfov_deg,
        "--hfov",
        help="The camera's horizontal field of view in degrees, 20-120 (recorded in "
        "synth.json; the shipped models were trained on 65: detect such a world with "
        "signhunter detect --hfov).",
    ),
    backgrounds: Path | None = typer.Option(
        None,
        "--backgrounds",
        help="Draw the signs into these street photographs (a box-only set keeps its own signs "
        "as boxes) with their lighting, blur, noise and JPEG, instead of the flat-shaded world.",
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Write into a non-empty folder."),
) -> None:
    """Write a synthetic survey: road segments in the ARTS v2 layout (XML + JPEG) that
    [bold]inspect[/], [bold]detect[/] and [bold]evaluate[/] read like real ones, with the truth
    (every sign, every camera pose) in OUT/truth/."""
    from signhunter.synth.config import SynthConfig, parse_size
    from signhunter.synth.generate import generate

    width, height = parse_size(size)
    cfg = SynthConfig(
        segments=segments,
        frames=frames,
        seed=seed,
        years=years,
        width=width,
        height=height,
        environment=environment,
        jpeg_quality=jpeg_quality,
        hfov_deg=hfov,
        backgrounds=None if backgrounds is None else str(backgrounds),
    )
    if backgrounds is not None:
        from signhunter.synth.backgrounds import load_backgrounds

        load_backgrounds(backgrounds)  # a bad folder is named before any work
    console = stderr_console()
    with progress(console) as bar:
        task = bar.add_task("synthesising", total=cfg.segments * cfg.years * cfg.frames, info="")

        def advance(done: int, total: int, segment: str) -> None:
            bar.update(task, completed=done, info=segment)

        summary = generate(cfg, out, progress=advance, overwrite=overwrite)
    envs = ", ".join(f"{n} {k}" for k, n in summary.environments.items())
    console.print(
        f"wrote {summary.segments} segment(s) x {years} survey(s) ({envs}) to {summary.out_dir}: "
        f"{summary.frames} frames at {width}x{height}, {summary.annotations} annotations of "
        f"{summary.distinct_signs} distinct signs in {summary.classes} classes; truth in "
        f"{summary.out_dir}/truth/. {summary.seconds:.1f} s, "
        f"{summary.frames_per_second:.1f} frames/s.",
        soft_wrap=True,
    )
