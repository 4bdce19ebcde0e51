"""The evidence test of ``changes`` over a grid of its settings, on two-year run folders.

Each WORLD:RUN pair is a ``synth --years`` world and the folder ``signhunter run`` wrote for
it (``RUN/2012``, ``RUN/2013``: signs, cameras and sightings). For every evidence radius and
least box score of the grid, the changes of the two years are detected again from the run's
own tables and scored against the world's truth (``evaluate-changes``' scoring: the other
survey's true path decides what is observable); the figures are pooled over the worlds.

    .venv/bin/python -m benchmarks.change_evidence data/years-6200:runs/years-6200 \\
        data/years-6300:runs/years-6300          # docs/changes.md, "Seen again"

A run folder without ``sightings.parquet`` (written before it) is read by its detections:
every score under their cut reads the same as the cut.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from signhunter.changes.config import ChangesConfig
from signhunter.changes.coverage import surveys_in
from signhunter.changes.scoring import score_changes
from signhunter.changes.stage import detect_changes
from signhunter.changes.truth import ViewGeometry, read_truth_poses, read_truth_signs
from signhunter.changes.years import survey_years
from signhunter.tables import read_table

RADII_M = (0.0, 5.0, 7.5, 10.0, 15.0)
SCORES = (0.5, 0.3, 0.2, 0.1)
TYPES = ("unchanged", "replaced", "added", "removed")


def world_runs(world: Path, run: Path):
    """Each consecutive year pair of ``world`` as the keyword arguments of ``detect_changes``
    and the scoring's truth, read once."""
    years = [y for y, _ in survey_years([world]) or []]
    truth = read_truth_signs(world)
    poses, geometry = read_truth_poses(world), ViewGeometry.of_world(world)
    for y0, y1 in zip(years, years[1:], strict=False):
        old, new = run / str(y0), run / str(y1)
        tables = {
            "old": read_table(old / "signs.parquet", "signs"),
            "new": read_table(new / "signs.parquet", "signs"),
            **surveys_in(old, new),
        }
        yield (y0, y1), tables, (truth, poses, geometry)


def scored(tables, truth, years, config: ChangesConfig) -> dict:
    result = detect_changes(tables["old"], tables["new"], config, **_rest(tables))
    return score_changes(result.table, truth[0], *years, 15.0, truth[1], truth[2])


def _rest(tables: dict) -> dict:
    return {k: v for k, v in tables.items() if k not in ("old", "new")}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pairs", nargs="+", help="WORLD:RUN_DIR of a two-year world")
    ap.add_argument(
        "--coverage",
        type=float,
        nargs="+",
        default=[ChangesConfig().coverage_m],
        help="coverage_m values (metres ahead a camera must have had a place) to grid too",
    )
    args = ap.parse_args(argv)
    runs = []
    for pair in args.pairs:
        world, _, run = pair.partition(":")
        runs += [(world, *r) for r in world_runs(Path(world), Path(run))]
    print("| coverage | evidence | least score | " + " | ".join(TYPES) + " | unconfirmed |")
    print("|---|---|---|" + "---|" * (len(TYPES) + 1))
    grid = [
        (ahead, radius, score)
        for ahead in args.coverage
        for radius in RADII_M
        for score in (SCORES if radius > 0 else SCORES[:1])
    ]
    for ahead, radius, score in grid:
        config = replace(ChangesConfig(), coverage_m=ahead, evidence_m=radius, evidence_score=score)
        pooled, unconfirmed = pooled_scores(runs, config)
        cells = [
            f"{_share(a[0], a[1])} / {_share(a[2], a[3])} ({a[0]}/{a[1]}, {a[2]}/{a[3]})"
            for a in pooled.values()
        ]
        label = f"{radius:g} m" if radius > 0 else "off"
        print(f"| {ahead:g} m | {label} | {score:g} | " + " | ".join(cells) + f" | {unconfirmed} |")


def pooled_scores(runs, config: ChangesConfig) -> tuple[dict, int]:
    """type -> [right, predicted less ignored, found, truth] summed over the year pairs, and the
    unconfirmed signs."""
    pooled = {t: [0, 0, 0, 0] for t in TYPES}
    unconfirmed = 0
    for _, years, tables, truth in runs:
        m = scored(tables, truth, years, config)
        unconfirmed += m["unconfirmed"]
        for t in TYPES:
            v = m["per_type"][t]
            got = (v["right"], v["predicted"] - v["ignored"], v["found"], v["truth"])
            pooled[t] = [a + b for a, b in zip(pooled[t], got, strict=True)]
    return pooled, unconfirmed


def _share(num: int, den: int) -> str:
    return "-" if den == 0 else f"{num / den:.2f}"


if __name__ == "__main__":
    main()
