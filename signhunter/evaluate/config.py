"""The evaluate stage's settings, declared once; the CLI maps its options onto these fields."""

from __future__ import annotations

import math
from dataclasses import dataclass

from signhunter.errors import ConfigError

DEFAULT_RADIUS_M = 15.0  # the paper's true-positive radius (Results, "Tracker")
# chosen on data/val (seed 3000): 2 m gave 0.910 of the TPs their label, 3 m 0.925, 5 m 0.925
DEFAULT_LABEL_COST_M = 3.0


@dataclass(frozen=True)
class EvaluateConfig:
    """``radius_m``: a prediction within this Haversine distance of a truth sign may match it.
    ``match_class``: also require the same label (the paper's evaluation is class-agnostic).
    ``label_cost_m``: what a label disagreement adds to a pair's distance when choosing among
    the matchings of the most pairs (:mod:`signhunter.evaluate.matching`: which sign of a post
    a prediction pairs with; never the count of pairs)."""

    radius_m: float = DEFAULT_RADIUS_M
    match_class: bool = False
    label_cost_m: float = DEFAULT_LABEL_COST_M

    def __post_init__(self) -> None:
        r = self.radius_m
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
            raise ConfigError(
                f"evaluate: the radius must be a positive number of metres, got {r!r}"
            )
        c = self.label_cost_m
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c) or c < 0:
            raise ConfigError(
                f"evaluate: the label cost must be a number of metres >= 0, got {c!r}"
            )
