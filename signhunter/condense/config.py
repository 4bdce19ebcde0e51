"""The condense stage's settings, declared once; the CLI maps its options onto these fields."""

from __future__ import annotations

import math
from dataclasses import dataclass

from signhunter.errors import ConfigError, unknown_name

SIGN_FILTERS = ("confidence", "count", "none")


@dataclass(frozen=True)
class CondenseConfig:
    """How tracks become signs.

    ``method``: ``foi``, ``weighted``, ``triangulation`` or ``mrf`` (docs/condense.md).
    ``weight_d0_m``: distance scale of the weighted average; a detection at range r weighs
    ``score / (1 + r / d0)**2`` (an inverse-variance weight for an error that grows with range).
    ``min_angle_deg``: rays whose effective angular spread is below this are called
    near-parallel; triangulation then falls back to the weighted average.
    ``max_range_m``: a triangulated point farther than this from every camera of the track (or
    behind one of them) is not trusted; fall back.
    ``mrf_*``: the energy weights of Krylov et al. (2018), Eq. 4 (alpha, beta; the stand-alone
    price is 1 - alpha - beta), the ICM sweep limit and the clustering distance.
    ``stitch_radius_m``: tracks of one label whose signs lie within this distance and that
    never share a frame are one sign, condensed together (``condense.stitch``; 0 turns it off).
    ``stitch_max_m`` and ``stitch_gate``: tracks farther apart than ``stitch_radius_m`` but
    within ``stitch_max_m`` are joined by the same rules when their positions agree within
    their own errors, ``d^2 = D^T (C_a + C_b)^-1 D <= stitch_gate`` (``C``: each track's
    uncalibrated ray-model covariance, so the gate is a tuned threshold, not a chi-square
    level; 0 turns it off; ``condense.stitch``).
    ``sign_filter``: which signs are kept: ``confidence`` (those whose confidence, from the
    logistic model of ``condense.confidence``, is at least ``min_confidence``; None: the
    model's own threshold), ``count`` (those of at least ``min_detections`` detections, or
    fewer with a mean score of at least ``single_min_score``) or ``none`` (every track is a
    sign, as in the paper). ``confidence_model``: the model's JSON file (None: the shipped one).
    ``label_model``: the label confidence's JSON file (``signhunter train label-confidence``;
    None: the shipped one).
    """

    method: str = "weighted"
    # chosen on the shipped detector's held-out segments (docs/results.md, "Choosing the
    # defaults"): stitching 8 m and dropping single sightings under 0.5 took the end-to-end F1
    # there from 0.70 to 0.77 (geometric tracker; learned 0.66 to 0.76)
    stitch_radius_m: float = 8.0
    # chosen on data/val and data/val2 (docs/results.md, "Duplicates"): joining one MUTCD
    # series and tracks boxed on top of each other took the pooled F1 from 0.859 to 0.871
    stitch_series: bool = True
    stitch_overlap_iou: float = 0.5
    # chosen on data/val and data/val2, checked on data/val3 (docs/results.md, "Stitching
    # within the tracks' own errors"): pooled F1 0.871 -> 0.887 (val3 0.833 -> 0.852), no
    # true positive lost
    stitch_max_m: float = 25.0
    stitch_gate: float = 6.0
    # confidence, not count: cross-validated by segment over 12 annotated segments no model was
    # trained on, with the shipped detector, the learned confidence at its own threshold gave
    # F1 0.819 against the count rule's 0.791 (docs/condense.md, benchmarks/sign_filters.py)
    sign_filter: str = "confidence"
    confidence_model: str | None = None
    label_model: str | None = None
    min_confidence: float | None = None
    min_detections: int = 2
    single_min_score: float = 0.5
    weight_d0_m: float = 10.0
    min_angle_deg: float = 2.0
    max_range_m: float = 150.0
    mrf_depth_weight: float = 0.1
    mrf_multiview_weight: float = 0.1
    mrf_icm_sweeps: int = 15
    mrf_cluster_m: float = 3.0
    mrf_min_camera_gap_m: float = 0.5

    def __post_init__(self) -> None:
        positive = {
            "weight_d0_m": self.weight_d0_m,
            "max_range_m": self.max_range_m,
            "mrf_cluster_m": self.mrf_cluster_m,
        }
        for name, value in positive.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"condense: {name} must be a positive number, got {value!r}")
        if not (math.isfinite(self.min_angle_deg) and 0 <= self.min_angle_deg < 90):
            raise ConfigError(
                f"condense: min_angle_deg must be in [0, 90), got {self.min_angle_deg!r}"
            )
        for name in ("mrf_depth_weight", "mrf_multiview_weight", "mrf_min_camera_gap_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"condense: {name} must be >= 0, got {value!r}")
        if self.mrf_depth_weight + self.mrf_multiview_weight >= 1:
            raise ConfigError(
                "condense: mrf_depth_weight + mrf_multiview_weight must be < 1 "
                "(the stand-alone price 1 - alpha - beta of Krylov et al., Eq. 4, must be positive)"
            )
        if not (math.isfinite(self.stitch_radius_m) and self.stitch_radius_m >= 0):
            raise ConfigError(
                f"condense: stitch_radius_m must be >= 0, got {self.stitch_radius_m!r}"
            )
        for name in ("stitch_max_m", "stitch_gate"):
            value = getattr(self, name)
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not (number and math.isfinite(value) and value >= 0):
                raise ConfigError(f"condense: {name} must be >= 0, got {value!r}")
        if not (math.isfinite(self.stitch_overlap_iou) and 0 <= self.stitch_overlap_iou <= 1):
            raise ConfigError(
                f"condense: stitch_overlap_iou must be in [0, 1], got {self.stitch_overlap_iou!r}"
            )
        if self.sign_filter not in SIGN_FILTERS:
            raise unknown_name("sign filter", self.sign_filter, SIGN_FILTERS)
        if self.min_confidence is not None and not (
            math.isfinite(self.min_confidence) and 0.0 <= self.min_confidence <= 1.0
        ):
            raise ConfigError(
                f"condense: min_confidence must be in [0, 1], got {self.min_confidence!r}"
            )
        if self.min_detections < 1:
            raise ConfigError(f"condense: min_detections must be >= 1, got {self.min_detections}")
        if not 0.0 <= self.single_min_score <= 1.0:
            raise ConfigError(
                f"condense: single_min_score must be in [0, 1], got {self.single_min_score!r}"
            )
        if self.mrf_icm_sweeps < 1:
            raise ConfigError(f"condense: mrf_icm_sweeps must be >= 1, got {self.mrf_icm_sweeps}")

    @property
    def mrf_standalone_price(self) -> float:
        return 1.0 - self.mrf_depth_weight - self.mrf_multiview_weight
