"""The sign catalogue of the synthetic world: every class with its MUTCD look, size and frequency.

A :class:`SignClass` names one sign by its MUTCD code as ARTS v2 writes it (plaques without the
trailing ``P``: ``W16-7`` is the MUTCD's W16-7P; speed limits carry the legend in the code:
``R2-140`` = SPEED LIMIT 40). Sizes are the MUTCD 2009 conventional-road (single lane) sizes,
converted from inches to metres; ``size_source`` names the MUTCD table (see docs/catalogue.md).

Frequencies (``weight``): the 50 classes of ``arts-v2-classes.json`` carry their ARTS v2
annotation counts verbatim. ARTS v2 has 121 further classes sharing the remaining 8,972
annotations (35,979 - 27,007); we do not know their names, so the long tail here is a set of
real, rarer MUTCD codes whose counts follow a geometric model of that unknown tail (203 at
rank 51 falling to 16 at rank 171, summing to 8,972), each tail class taking the count of an
evenly spaced rank. The tail therefore has the real tail's shape but only the share of the
classes it names (see :data:`TAIL_MODEL`).

The classes, their colour schemes and the ARTS counts are package data
(``synth/data/catalogue.json``, one class a line); nothing is read at import time:
:func:`catalogue` reads the file on first call and caches the table.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib.resources import files

import numpy as np

from signhunter.errors import unknown_name

INCH = 0.0254

# Colours (RGB, uint8) of retroreflective sheeting as it appears in a daylight photograph.
WHITE = (242, 242, 238)
BLACK = (22, 22, 24)
RED = (196, 30, 42)
YELLOW = (250, 200, 22)
FYG = (196, 226, 36)  # fluorescent yellow-green (school and pedestrian warnings)
GREEN = (0, 112, 74)
BLUE = (0, 72, 150)
ORANGE = (244, 122, 22)
BROWN = (110, 64, 34)

COLOURS = {
    "WHITE": WHITE,
    "BLACK": BLACK,
    "RED": RED,
    "YELLOW": YELLOW,
    "FYG": FYG,
    "GREEN": GREEN,
    "BLUE": BLUE,
    "ORANGE": ORANGE,
    "BROWN": BROWN,
}

# MUTCD Section 2A.18: bottom edge at least 5 ft above the road in rural districts, 7 ft where
# parking or pedestrians occur; reference location signs and object markers 4 ft; overhead
# signs at least 17 ft (we use the minima: surveys see mostly minimum-height installations).
POST_RURAL = 5 * 12 * INCH
POST_URBAN = 7 * 12 * INCH
POST_LOW = 4 * 12 * INCH
POST_OVERHEAD = 17 * 12 * INCH

SHAPES = (
    "octagon",
    "diamond",
    "rectangle",
    "circle",
    "triangle",
    "pentagon",
    "shield_interstate",
    "crossbuck",
    "pennant",
)

ARTS_TOTAL_ANNOTATIONS = 35979
ARTS_TOP50_ANNOTATIONS = 27007
ARTS_UNLISTED_CLASSES = 121


@dataclass(frozen=True)
class TailModel:
    """Geometric model of ARTS v2's unlisted classes: count(rank) = first * ratio**(rank - 51)."""

    first_rank: int = 51
    last_rank: int = 171
    first_count: float = 203.0
    total: int = ARTS_TOTAL_ANNOTATIONS - ARTS_TOP50_ANNOTATIONS  # 8,972

    @property
    def ratio(self) -> float:
        # Solve first * (1 - q**n) / (1 - q) = total for q by bisection (monotone in q).
        n = self.last_rank - self.first_rank + 1
        lo, hi = 0.5, 0.999999
        for _ in range(80):
            q = 0.5 * (lo + hi)
            s = self.first_count * (1 - q**n) / (1 - q)
            lo, hi = (q, hi) if s < self.total else (lo, q)
        return 0.5 * (lo + hi)

    def count(self, rank: int) -> float:
        return self.first_count * self.ratio ** (rank - self.first_rank)

    def counts(self, n_classes: int) -> list[int]:
        """Counts for ``n_classes`` tail classes taking evenly spaced ranks 51..171."""
        ranks = np.linspace(self.first_rank, self.last_rank, n_classes)
        q = self.ratio
        return [int(round(self.first_count * q ** (r - self.first_rank))) for r in ranks]


TAIL_MODEL = TailModel()


@dataclass(frozen=True)
class SignClass:
    """One sign class.

    ``legend``: text lines separated by ``"\\n"`` (lines of digits are drawn larger);
    ``symbol``: name of a pictogram drawn by :mod:`signhunter.synth.faces` (or None);
    ``layout``: how legend and symbol share the face ("text", "symbol", "text_symbol" = text
    above the symbol, "symbol_text", "custom" = drawn by a dedicated routine);
    ``variants``: alternative legends an instance may carry (route numbers, street names);
    ``weight``: relative frequency (ARTS v2 annotation count, or the tail model's count);
    ``post_height_m``: typical height of the sign's bottom edge above the road;
    ``placement``: hints for the world ("rural", "town", "highway", "intersection", "curve",
    "crossing", "assembly", "overhead", "plaque"); ``partners``: codes that share its post;
    ``size_source``: the MUTCD table the size comes from; ``uncertain``: the look or meaning is
    our best guess (Vermont-specific codes, ambiguous codes), see docs/catalogue.md.
    """

    code: str
    name: str
    family: str
    shape: str
    width_m: float
    height_m: float
    background: tuple[int, int, int]
    border: tuple[int, int, int]
    legend_colour: tuple[int, int, int]
    legend: str
    symbol: str | None
    weight: float
    post_height_m: float
    layout: str = "text"
    variants: tuple[str, ...] = ()
    placement: tuple[str, ...] = ()
    partners: tuple[str, ...] = ()
    size_source: str = ""
    in_arts_top50: bool = False
    uncertain: bool = False
    note: str = ""

    @property
    def aspect(self) -> float:
        """Width over height of the face image."""
        return self.width_m / self.height_m


@lru_cache(maxsize=1)
def _data() -> dict:
    return json.loads(files("signhunter.synth").joinpath("data/catalogue.json").read_text("utf-8"))


def arts_v2_counts() -> dict[str, int]:
    """Annotation counts of the 50 most frequent ARTS v2 classes (from the dataset summary of
    JawadGigyani/Geo-Localization-of-Traffic-Signs, ``../shared/data/arts-v2-classes.json``;
    tests check that the two agree)."""
    return dict(_data()["arts_v2_counts"])


def schemes() -> dict[str, tuple[tuple[int, int, int], ...]]:
    """Colour scheme name -> (background, border, legend) as RGB."""
    return {k: tuple(COLOURS[c] for c in v) for k, v in _data()["schemes"].items()}


def _post_height(value) -> float:
    return {"rural": POST_RURAL, "urban": POST_URBAN, "low": POST_LOW, None: POST_RURAL}.get(
        value, value
    )


def _speed(code: str) -> str:
    """The speed-limit legend of an ARTS R2-1xx code: R2-140 -> '40'."""
    return code.split("-")[1][1:]


def _sign_class(row: dict, weight: float, in_arts: bool, scheme) -> SignClass:
    legend, layout = row["legend"], row.get("layout", "text")
    if row["code"].startswith("R2-1"):
        legend, layout = f"SPEED\nLIMIT\n{_speed(row['code'])}", "text"
    bg, border, fg = scheme
    return SignClass(
        code=row["code"],
        name=row["name"],
        family=row["family"],
        shape=row["shape"],
        width_m=round(row["width_in"] * INCH, 4),
        height_m=round(row["height_in"] * INCH, 4),
        background=bg,
        border=border,
        legend_colour=fg,
        legend=legend,
        symbol=row["symbol"],
        weight=weight,
        post_height_m=round(_post_height(row.get("post")), 3),
        layout=layout,
        variants=tuple(row.get("variants", ())),
        placement=tuple(row.get("placement", ("rural", "town"))),
        partners=tuple(row.get("partners", ())),
        size_source=row.get("source", ""),
        in_arts_top50=in_arts,
        uncertain=bool(row.get("uncertain", False)),
        note=row.get("note", ""),
    )


@lru_cache(maxsize=1)
def _table() -> tuple[SignClass, ...]:
    rows, counts, by_scheme = _data()["classes"], arts_v2_counts(), schemes()
    n_tail = sum(1 for r in rows if r["code"] not in counts)
    tail_counts = iter(TAIL_MODEL.counts(n_tail))
    out = []
    for row in rows:
        in_arts = row["code"] in counts
        weight = float(counts[row["code"]]) if in_arts else float(next(tail_counts))
        out.append(_sign_class(row, weight, in_arts, by_scheme[row["scheme"]]))
    return tuple(out)


def catalogue() -> tuple[SignClass, ...]:
    """Every sign class, in a fixed order: the 50 ARTS v2 classes by frequency, then the tail."""
    return _table()


def class_codes() -> list[str]:
    """The class codes in catalogue order (the label names the detector learns)."""
    return [c.code for c in catalogue()]


@lru_cache(maxsize=1)
def _by_code() -> dict[str, SignClass]:
    return {c.code: c for c in catalogue()}


def get_class(code: str) -> SignClass:
    """The class of a code; an unknown code raises ConfigError ('expected one of ...')."""
    try:
        return _by_code()[code]
    except KeyError:
        raise unknown_name("sign class", code, class_codes()) from None


def class_weights() -> np.ndarray:
    """Relative frequencies of the classes in catalogue order, summing to 1 (float64)."""
    w = np.array([c.weight for c in catalogue()], dtype=np.float64)
    return w / w.sum()
