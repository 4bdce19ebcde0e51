"""The held-out worlds the defaults are chosen on, made on demand, their detections kept.

    .venv/bin/python -m benchmarks.validation_worlds [NAME ...] [--store]

Each world of ``benchmarks/worlds/worlds.json`` (a name and a seed: no model was trained on
these seeds; the defaults are chosen on them, never on a test world; an ``environment`` where
it is not ``mixed``) is made as a user would:

    signhunter synth data/NAME --segments 6 --frames 60 --seed SEED [--environment ENV]  # 45 s
    signhunter detect data/NAME -o runs/NAME-dets-ship.parquet           # about 13 min
    signhunter track runs/NAME-dets-ship.parquet -o runs/e2e/NAME-mot-tracks.parquet

The detections are the slow part on two cores. ``benchmarks/worlds/NAME-dets.parquet`` keeps
them: where that table was made by the shipped detector at the stage's default settings (its
``model_sha256`` the shipped model's fingerprint; score cut, transform, offsets and precision
the defaults; a float runtime, whose boxes agree within 4e-4 px) it is copied to ``runs/``
instead, its segment folders pointed at ``data/NAME``; any other stored table is named and
not used. ``--store`` keeps such detections in the store where it has none that qualify (one
that does not is replaced). Whatever exists already is kept: a world folder (where its
``synth.json`` names the world's seed and size; otherwise the run stops and names it) and a
table under ``runs/``. The tracks are not stored: they are made
from the detections with the shipped tracker. The benchmarks then read
``runs/e2e/NAME-mot-tracks.parquet`` with ``data/NAME`` (``benchmarks.inventory_calibration``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from signhunter.detect.config import DetectConfig
from signhunter.detect.weights import model_fingerprint
from signhunter.errors import SignhunterError
from signhunter.tables import read_table, write_table

STORE = Path(__file__).parent / "worlds"
WORLDS_FILE = STORE / "worlds.json"
FLOAT_RUNTIMES = ("torch", "openvino", "onnx")  # the same boxes within 4e-4 px (benchmarks.md)


WORLD_KEYS = {"seed": None, "segments": None, "frames": None, "environment": "mixed"}
"""What a world's ``synth.json`` must agree on, with the value an unnamed key stands for."""


class WorldError(Exception):
    """A world folder or a table that is not what the worlds file says."""


def read_worlds(path: Path = WORLDS_FILE) -> dict[str, dict]:
    """``name -> {"seed": int, "segments": int, "frames": int[, "environment": str]}`` from
    the worlds file."""
    worlds = json.loads(Path(path).read_text())["worlds"]
    return {w["name"]: w for w in worlds}


def _value(record: dict, key: str):
    return record.get(key, WORLD_KEYS[key])


def shipped_settings() -> dict:
    """The detect stage's settings that shape its detections, as the shipped defaults record
    them (``offsets`` ``auto`` is recorded as what it resolved to: ``fused`` with the shipped
    range model)."""
    d = DetectConfig()
    return {
        "score_threshold": d.score_threshold,
        "transform": d.transform,
        "offsets": "fused",
        "boxes_only": d.boxes_only,
        "precision": d.precision,
    }


def detections_problem(meta: dict, fingerprint: str) -> str | None:
    """Why a detections table of this metadata is not the shipped detector's at the default
    settings, or None where it is."""
    made_by = meta.get("model_sha256")
    if not made_by:
        return "no recorded detector"
    if made_by != fingerprint:
        return f"made by detector {str(made_by)[:12]}, not the shipped one"
    for key, want in shipped_settings().items():
        if meta.get(key) != want:
            return f"made with {key} {meta.get(key)!r}, not the default {want!r}"
    if meta.get("runtime") not in FLOAT_RUNTIMES:
        return f"made on runtime {meta.get('runtime')!r}, not one of {', '.join(FLOAT_RUNTIMES)}"
    return None


def _meta(path: Path) -> dict:
    return dict(read_table(path, "detections").attrs.get("signhunter") or {})


def stored_detections(name: str, store: Path, fingerprint: str) -> tuple[Path | None, str]:
    """``(path, why)``: the stored detections of world ``name`` when made by the detector of
    this ``fingerprint`` at the default settings; otherwise None and why not."""
    path = store / f"{name}-dets.parquet"
    if not path.is_file():
        return None, "none stored"
    problem = detections_problem(_meta(path), fingerprint)
    if problem:
        return None, f"{path}: {problem}"
    return path, "stored"


def check_world_folder(world: dict, folder: Path) -> None:
    """Raise :class:`WorldError` unless ``folder/synth.json`` names ``world``'s seed, segments,
    frames and environment."""
    path = folder / "synth.json"
    try:
        config = json.loads(path.read_text())["config"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise WorldError(f"{path}: not a synth world's record ({e})") from e
    for key in WORLD_KEYS:
        if _value(config, key) != _value(world, key):
            raise WorldError(
                f"{path}: {key} {_value(config, key)!r}, but world {world['name']} has "
                f"{_value(world, key)!r}"
                f" (move the folder away to make the world)"
            )


def synth_args(world: dict) -> list[str]:
    """``signhunter synth``'s options that make ``world`` (after the folder)."""
    args = ["--segments", str(world["segments"]), "--frames", str(world["frames"])]
    args += ["--seed", str(world["seed"])]
    if _value(world, "environment") != WORLD_KEYS["environment"]:
        args += ["--environment", world["environment"]]
    return args


def repoint(src: Path, dest: Path, folder: Path) -> None:
    """Copy detections ``src`` to ``dest`` with every segment's folder set to ``folder/SEG``;
    :class:`WorldError` where a segment has no folder there."""
    df = read_table(src, "detections")
    meta = dict(df.attrs.get("signhunter") or {})
    segments = {seg: (folder / seg).resolve() for seg in meta.get("segments", {})}
    missing = [seg for seg, path in segments.items() if not path.is_dir()]
    if missing:
        raise WorldError(f"{src}: segment(s) {', '.join(missing)} have no folder under {folder}")
    meta["segments"] = {seg: str(path) for seg, path in segments.items()}
    write_table(df, dest, "detections", meta)


def _run(*args: str) -> None:
    print("$ signhunter " + " ".join(args), flush=True)
    subprocess.run([sys.executable, "-m", "signhunter", *args], check=True)


def make_world(
    world: dict, data: Path, runs: Path, store: Path, fingerprint: str, keep: bool
) -> str:
    """Make one world's folder, detections and tracks; returns where the detections came from."""
    name = world["name"]
    folder, dets = data / name, runs / f"{name}-dets-ship.parquet"
    tracks = runs / "e2e" / f"{name}-mot-tracks.parquet"
    if folder.is_dir():
        check_world_folder(world, folder)
    else:
        _run("synth", str(folder), *synth_args(world))
    runs.mkdir(parents=True, exist_ok=True)
    source = "kept"
    if not dets.is_file():
        stored, why = stored_detections(name, store, fingerprint)
        if stored is not None:
            repoint(stored, dets, folder)
            source = "stored"
        else:
            print(f"{name}: detecting ({why})", flush=True)
            _run("detect", str(folder), "-o", str(dets))
            source = "detected"
    if keep and stored_detections(name, store, fingerprint)[0] is None:
        made = read_table(dets, "detections")
        meta = dict(made.attrs.get("signhunter") or {})
        problem = detections_problem(meta, fingerprint)
        if problem is None:
            write_table(made, store / f"{name}-dets.parquet", "detections", meta)
            source += ", stored"
        else:
            print(f"{name}: {dets} not stored: {problem}", flush=True)
    if not tracks.is_file():
        tracks.parent.mkdir(parents=True, exist_ok=True)
        _run("track", str(dets), "-o", str(tracks))
    return source


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", help="worlds of worlds.json (default: all)")
    ap.add_argument("--data", type=Path, default=Path("data"))
    ap.add_argument("--runs", type=Path, default=Path("runs"))
    ap.add_argument(
        "--store",
        action="store_true",
        help="store the shipped detector's detections where the store has none of its own "
        "(a stored table of another detector or settings is replaced)",
    )
    args = ap.parse_args(argv)
    worlds = read_worlds()
    unknown = [n for n in args.names if n not in worlds]
    if unknown:
        ap.error(f"unknown world(s) {', '.join(unknown)}; expected one of {', '.join(worlds)}")
    fingerprint = model_fingerprint()
    done = {}
    for name in args.names or list(worlds):
        try:
            done[name] = make_world(
                worlds[name], args.data, args.runs, STORE, fingerprint, args.store
            )
        except (WorldError, SignhunterError) as e:  # a world folder or a table not as expected
            print(f"error: {e}", file=sys.stderr)
            return 1
        except subprocess.CalledProcessError as e:  # signhunter printed its own error
            print(
                f"error: {name}: signhunter {e.cmd[3]} exited with {e.returncode}", file=sys.stderr
            )
            return 1
    print("; ".join(f"{n}: detections {s}" for n, s in done.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
