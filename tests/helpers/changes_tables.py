"""Hand-made signs tables and a hand-made yearly truth for the change-detection tests.

Positions are metres east/north of one point on the Haversine sphere, so distances come back
as written (to ~1e-9 m)."""

from __future__ import annotations

import pandas as pd
from hand_signs import at, build_signs


def signs(items, segment: str = "seg_000", **extra) -> pd.DataFrame:
    """``items``: (sign_id, label, east, north); ``extra``: column -> list of per-row values."""
    df = build_signs([(sign_id, segment, label, e, n) for sign_id, label, e, n in items])
    for name, values in extra.items():
        df[name] = values
    return df


# one road, two years: post 0 unchanged, post 1 moved 20 m, post 2 replaced (R2-1 -> R3-1),
# post 3 removed, post 4 added; post 5 unchanged but never boxed in 2013 (unobservable)
OLD = [(0, "R1-1", 0.0, 0.0), (1, "W1-1", 100.0, 0.0), (2, "R2-1", 200.0, 0.0),
       (3, "D3-1", 300.0, 0.0)]  # fmt: skip
NEW = [(10, "R1-1", 3.0, 0.0), (11, "W1-1", 120.0, 0.0), (12, "R3-1", 200.5, 0.5),
       (13, "M1-1", 500.0, 0.0)]  # fmt: skip


def truth_world() -> pd.DataFrame:
    """A ``truth_signs`` table for :data:`OLD` / :data:`NEW` (years 2012, 2013)."""
    rows = []

    def add(year, post, label, east, present=True, annotated=True):
        lat, lon = at(east, 0.0)
        rows.append(
            {
                "sign_id": f"{label}_{post}_{east:g}",
                "segment": f"{year}/seg_000",
                "road": "seg_000",
                "year": year,
                "label": label,
                "lat": lat,
                "lon": lon,
                "side": "right",
                "post_id": post,
                "slot": 0,
                "present": present,
                "annotated": annotated,
            }
        )

    add(2012, 0, "R1-1", 1.0)
    add(2013, 0, "R1-1", 1.0)
    add(2012, 1, "W1-1", 100.0)
    add(2013, 1, "W1-1", 121.0)
    add(2012, 2, "R2-1", 200.0)
    add(2013, 2, "R3-1", 200.0)
    add(2012, 3, "D3-1", 300.0)
    add(2013, 3, "D3-1", 300.0, present=False, annotated=False)
    add(2013, 4, "M1-1", 501.0)
    add(2012, 5, "W3-1", 400.0)
    add(2013, 5, "W3-1", 400.0, annotated=False)
    return pd.DataFrame(rows)
