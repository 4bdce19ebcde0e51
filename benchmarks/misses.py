"""Why a truth sign is missed: how often the detector found it over the cut.

    python -m benchmarks.misses DETECTIONS SURVEY_DIR MATCHES [DETECTIONS SURVEY_DIR MATCHES ...]

For each world: ``DETECTIONS`` the table the map was made from (``signhunter detect``, or the
tracks of ``signhunter track``: every detection with its columns), ``SURVEY_DIR`` the world's
folder (its annotations), ``MATCHES`` ``evaluate``'s matches of the map. Every false negative
is counted by the number of the world's detections that matched one of its boxes (IoU >= 0.5,
one-to-one per frame, :func:`signhunter.track.mot.truth_sign_ids`): 0 (never detected over
the detector's cut: no tracker or condensing can map it), 1 (a single sighting, which the sign
filter weighs against the false tracks of one detection), 2-3, and 4 or more (found, and lost
later: tracked into another sign, or condensed more than the radius away). Prints one line a
world and the pool; ``--json`` writes the counts.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd

BINS = ("never", "once", "2-3", "4+")


def sightings(detection_signs, segments) -> Counter:
    """``(segment, sign_id) -> number of detections`` matched to that sign (None: unmatched)."""
    out: Counter = Counter()
    for seg, sign in zip(segments, detection_signs, strict=True):
        if sign is not None:
            out[(str(seg), str(sign))] += 1
    return out


def bin_of(n: int) -> str:
    """The :data:`BINS` entry of a sign found ``n`` times."""
    return BINS[0] if n == 0 else BINS[1] if n == 1 else BINS[2] if n <= 3 else BINS[3]


def miss_counts(matches: pd.DataFrame, seen: Counter) -> dict[str, int]:
    """How many of ``matches``' false negatives fall in each of :data:`BINS`."""
    fn = matches[matches["outcome"] == "FN"]
    counts = dict.fromkeys(BINS, 0)
    for seg, sign in zip(fn["segment"].astype(str), fn["truth_sign_id"].astype(str), strict=True):
        counts[bin_of(seen[(seg, sign)])] += 1
    return counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("worlds", nargs="+", help="DETECTIONS SURVEY_DIR MATCHES triples")
    ap.add_argument("--json", type=Path, help="write the counts here")
    args = ap.parse_args(argv)
    if len(args.worlds) % 3:
        ap.error("give DETECTIONS SURVEY_DIR MATCHES triples")
    from signhunter.errors import SignhunterError
    from signhunter.io.segments import read_survey
    from signhunter.tables import read_table
    from signhunter.track.mot import truth_sign_ids

    report, pool = {}, dict.fromkeys(BINS, 0)
    for dets_path, survey_dir, matches_path in np.reshape(args.worlds, (-1, 3)):
        try:
            survey = read_survey([Path(survey_dir)])
            dets = read_table(dets_path, "detections").reset_index(drop=True)
            matches = read_table(matches_path, "matches")
        except SignhunterError as e:  # a bad path, a corrupt file, another table
            print(f"error: {e}", file=sys.stderr)
            return 1
        seen = sightings(truth_sign_ids(dets, survey.annotations), dets["segment"])
        counts = miss_counts(matches, seen)
        report[str(survey_dir)] = counts
        pool = {k: pool[k] + counts[k] for k in BINS}
        print(f"{survey_dir}: {sum(counts.values())} missed: " + _line(counts))
    print(f"all: {sum(pool.values())} missed: " + _line(pool))
    if args.json:
        args.json.write_text(json.dumps({"worlds": report, "all": pool}, indent=2) + "\n")
    return 0


def _line(counts: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in counts.items())


if __name__ == "__main__":
    raise SystemExit(main())
