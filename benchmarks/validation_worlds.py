"""The held-out worlds the defaults are chosen on, made on demand, their detections kept.

    .venv/bin/python -m benchmarks.validation_worlds [NAME ...] [--store]

Each world of ``benchmarks/worlds/worlds.json`` (a name and a seed: no model was trained on
these seeds; the defaults are chosen on them, never on a test world) is made as a user would:

    signhunter synth data/NAME --segments 6 --frames 60 --seed SEED      # about 45 s
    signhunter detect data/NAME -o runs/NAME-dets-ship.parquet           # about 35 min
    signhunter track runs/NAME-dets-ship.parquet -o runs/e2e/NAME-mot-tracks.parquet

The detections are the slow part on two cores. ``benchmarks/worlds/NAME-dets.parquet`` keeps
them: where that table was made by the shipped detector (its ``model_sha256`` the shipped
model's fingerprint) it is copied to ``runs/`` instead, its segment folders pointed at
``data/NAME``; a stored table of another detector is named and not used. ``--store`` keeps
the shipped detector's detections in the store where it has none. Whatever exists already
(a world folder, a table under ``runs/``) is kept. The tracks are not stored: they are made
from the detections with the shipped tracker. The benchmarks then read
``runs/e2e/NAME-mot-tracks.parquet`` with ``data/NAME`` (``benchmarks.inventory_calibration``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from signhunter.detect.weights import model_fingerprint
from signhunter.tables import read_table, write_table

STORE = Path(__file__).parent / "worlds"
WORLDS_FILE = STORE / "worlds.json"


def read_worlds(path: Path = WORLDS_FILE) -> dict[str, dict]:
    """``name -> {"seed": int, "segments": int, "frames": int}`` from the worlds file."""
    worlds = json.loads(Path(path).read_text())["worlds"]
    return {w["name"]: w for w in worlds}


def stored_detections(name: str, store: Path, fingerprint: str) -> tuple[Path | None, str]:
    """``(path, why)``: the stored detections of world ``name`` when made by the detector of
    this ``fingerprint``; otherwise None and why not."""
    path = store / f"{name}-dets.parquet"
    if not path.is_file():
        return None, "none stored"
    made_by = read_table(path, "detections").attrs.get("signhunter", {}).get("model_sha256")
    if made_by != fingerprint:
        return None, f"{path} was made by detector {str(made_by)[:12]}, not the shipped one"
    return path, "stored"


def repoint(src: Path, dest: Path, folder: Path) -> None:
    """Copy detections ``src`` to ``dest`` with every segment's folder set to ``folder/SEG``."""
    df = read_table(src, "detections")
    meta = dict(df.attrs.get("signhunter", {}))
    meta["segments"] = {seg: str((folder / seg).resolve()) for seg in meta.get("segments", {})}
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
    if not folder.is_dir():
        size = ("--segments", str(world["segments"]), "--frames", str(world["frames"]))
        _run("synth", str(folder), *size, "--seed", str(world["seed"]))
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
        meta = made.attrs["signhunter"]
        if meta.get("model_sha256") == fingerprint:
            write_table(made, store / f"{name}-dets.parquet", "detections", meta)
            source += ", stored"
        else:
            print(f"{name}: {dets} was not made by the shipped detector; not stored")
    if not tracks.is_file():
        tracks.parent.mkdir(parents=True, exist_ok=True)
        _run("track", str(dets), "-o", str(tracks))
    return source


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", help="worlds of worlds.json (default: all)")
    ap.add_argument("--data", type=Path, default=Path("data"))
    ap.add_argument("--runs", type=Path, default=Path("runs"))
    ap.add_argument("--store", action="store_true", help="keep new detections in the store")
    args = ap.parse_args(argv)
    worlds = read_worlds()
    unknown = [n for n in args.names if n not in worlds]
    if unknown:
        ap.error(f"unknown world(s) {', '.join(unknown)}; expected one of {', '.join(worlds)}")
    fingerprint = model_fingerprint()
    args.runs.mkdir(parents=True, exist_ok=True)
    done = {}
    for name in args.names or list(worlds):
        done[name] = make_world(worlds[name], args.data, args.runs, STORE, fingerprint, args.store)
    print("; ".join(f"{n}: detections {s}" for n, s in done.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
