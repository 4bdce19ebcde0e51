"""The change detector's settings, declared once; the CLI maps its options onto these fields.

Where each default comes from (docs/changes.md):

* ``level`` 0.99: the chi-square level of the "same place" test. A sign whose two positions
  differ by less than the 99 % ellipse of their combined uncertainty is *not* moved; one in a
  hundred unchanged signs is called moved when the uncertainties are right.
* ``sigma_m`` 2.5 m: the per-axis sigma of a sign's position where the table carries no
  covariance. With ``spread_m`` and ``n_views`` the variance grows by ``spread_m**2 /
  n_views`` (the standard error of the track's mean). Chosen on data/val (133 true signs of
  the shipped pipeline, docs/changes.md): the median of ``|e|^2 / sigma^2`` over their true
  errors ``e`` is 1.61 at 2.5 m and 1.12 at 3 m, against the chi-square's 1.39.
* ``floor_m`` 1.5 m: added (squared, on both axes) to a covariance a table carries: what a
  sign's own covariance leaves out (the survey's GPS bias, the range bias its views share).
  Chosen on data/val: the shipped pipeline's own covariances put 85 % of the true errors inside
  their 99 % ellipse; with a floor of 1 m 97.7 %, of 1.5 m 99.2 %, what the chi-square law
  promises at ``level``.
* ``gate_m`` 25 m: two signs of the same label farther apart than this are never one sign
  (a post moved across a driveway or to the next pole is still the same sign; beyond, it is
  one sign removed and another added).
* ``facing_gate_deg`` 90: signs whose faces point more than this apart serve different
  directions and are never paired (used when both tables carry ``facing_deg``).
* ``align``: remove each road's survey-to-survey offset (the median displacement of the
  same-label pairs, ``min_align_pairs`` of them at least) before testing for movement; a
  GPS bias that stays for a whole drive shifts every sign of a survey alike.
* ``min_label_score`` 0.5 and ``label_trust`` (``label_score``): with the column
  ``label_trust`` names in both tables (:data:`LABEL_TRUST`: the vote's share
  ``label_score``, or ``label_confidence``, the probability that the label is right), a label
  change between two signs either of which scores below ``min_label_score`` there is not
  trusted: the pair is judged by position only. Where a table lacks ``label_confidence``,
  its ``label_score`` stands in (a table written before it), so the two tables may then be
  read by different columns against the one cut.
* ``look_alike_changes`` (off): a label change between two codes of one look (one MUTCD
  series and one shape and colours: :func:`~signhunter.condense.stitch.look_alike`, ``D10-2``
  and ``D10-3``) is not trusted either: those are the codes a reading confuses, and the other
  survey's boxes cannot tell the change from a misreading (each survey's own boxes of its sign
  have the other's look). On the two-year worlds of seeds 6200 and 6300 all such claims were
  wrong (docs/changes.md, "Seen again").
* ``coverage_m`` 50 m: with the camera poses of the other survey (its detections), a sign left
  without a partner is ``unsurveyed`` instead of removed (or added) unless one of that survey's
  frames had it in view within this many metres ahead (:mod:`signhunter.changes.coverage`).
* ``evidence_m`` 10 m, ``evidence_frames`` 1, ``evidence_score`` 0.1: with the other survey's
  sightings (every box of its detection pass down to the sightings threshold: ``run``'s
  ``sightings.parquet``; else its detections), a sign left without a partner is
  ``unconfirmed`` instead of removed (or added) where that survey boxed a sign alike its own
  (one MUTCD series and look: :func:`~signhunter.condense.stitch.look_alike`), scoring at
  least ``evidence_score``, within ``evidence_m`` of its place in at least ``evidence_frames``
  frames, and a replacement it undoes is split into its two signs
  (:mod:`signhunter.changes.evidence`; 0: off). Chosen on the two-year worlds of seeds 6200 and
  6300 (docs/changes.md, "Seen again"; ``python -m benchmarks.change_evidence``): pooled,
  replaced 0.32 -> 0.83, added 0.25 -> 0.59, removed 0.33 -> 0.79 precision against the test
  off, with removed recall 0.55 -> 0.75.
* ``min_claim_confidence`` 0 (off): a sign left unpaired whose own ``confidence`` (condense's
  learned probability that it is a sign) is under this is ``unconfirmed`` too: a doubtful sign
  is as likely a false positive of its survey as a change (tables without the column are not
  checked). It was 0.5, chosen on seed 6200 when the evidence read only the detections (added
  0.40 -> 0.44, removed 0.25 -> 0.30); with the sightings it only costs removals: on seeds
  6200 and 6300 pooled, off against 0.5, removed 0.79 / 0.75 (15/19) against 0.81 / 0.65
  (13/16), added 0.59 / 0.67 (10/17) against 0.64 / 0.60 (9/14) (docs/changes.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from signhunter.errors import ConfigError

CHANGE_TYPES = ("unchanged", "moved", "replaced", "added", "removed")
LABEL_TRUST = ("label_score", "label_confidence")  # what a label change is trusted by
# a sign one survey has and the other's camera never had in view: no change can be told
UNSURVEYED = "unsurveyed"
# a sign one survey mapped and the other detected at its place but did not map: no claim
UNCONFIRMED = "unconfirmed"
NO_CLAIM = (UNSURVEYED, UNCONFIRMED)
PAIRED = ("unchanged", "moved", "replaced")
SLOT_COST = 1.0  # a pair of different slots (both known) costs this much more


def _positive(name: str, value) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ConfigError(f"changes: {name} must be a positive number, got {value!r}")


@dataclass(frozen=True)
class ChangesConfig:
    level: float = 0.99
    sigma_m: float = 2.5
    floor_m: float = 1.5
    gate_m: float = 25.0
    facing_gate_deg: float = 90.0
    align: bool = True
    min_align_pairs: int = 3
    min_label_score: float = 0.5
    label_trust: str = "label_score"
    look_alike_changes: bool = False
    coverage_m: float = 50.0
    evidence_m: float = 10.0
    evidence_frames: int = 1
    evidence_score: float = 0.1
    min_claim_confidence: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.level, (int, float)) and 0.0 < self.level < 1.0):
            raise ConfigError(f"changes: the level must lie in (0, 1), got {self.level!r}")
        if not (isinstance(self.floor_m, (int, float)) and math.isfinite(self.floor_m)) or (
            self.floor_m < 0
        ):
            raise ConfigError(f"changes: floor_m must be >= 0 metres, got {self.floor_m!r}")
        for name in ("sigma_m", "gate_m", "facing_gate_deg", "coverage_m"):
            _positive(name, getattr(self, name))
        if not (isinstance(self.evidence_m, (int, float)) and math.isfinite(self.evidence_m)) or (
            self.evidence_m < 0
        ):
            raise ConfigError(f"changes: evidence_m must be >= 0 metres, got {self.evidence_m!r}")
        if not (
            isinstance(self.evidence_score, (int, float))
            and not isinstance(self.evidence_score, bool)
            and 0.0 <= self.evidence_score <= 1.0
        ):
            raise ConfigError(
                f"changes: evidence_score must be in [0, 1], got {self.evidence_score!r}"
            )
        if not (
            isinstance(self.min_claim_confidence, (int, float))
            and 0.0 <= self.min_claim_confidence <= 1.0
        ):
            raise ConfigError(
                "changes: min_claim_confidence must be in [0, 1], "
                f"got {self.min_claim_confidence!r}"
            )
        if self.label_trust not in LABEL_TRUST:
            raise ConfigError(
                f"changes: unknown label_trust {self.label_trust!r}: expected one of "
                + ", ".join(LABEL_TRUST)
            )
        if not (
            isinstance(self.min_label_score, (int, float)) and 0.0 <= self.min_label_score <= 1.0
        ):
            raise ConfigError(
                f"changes: min_label_score must be in [0, 1], got {self.min_label_score!r}"
            )
        if not isinstance(self.look_alike_changes, bool):
            got = self.look_alike_changes
            raise ConfigError(f"changes: look_alike_changes must be true or false, got {got!r}")
        if not isinstance(self.evidence_frames, int) or self.evidence_frames < 1:
            raise ConfigError(
                f"changes: evidence_frames must be a positive integer, got {self.evidence_frames!r}"
            )
        if not isinstance(self.min_align_pairs, int) or self.min_align_pairs < 1:
            raise ConfigError(
                f"changes: min_align_pairs must be a positive integer, got {self.min_align_pairs!r}"
            )

    @property
    def threshold(self) -> float:
        """The chi-square quantile of 2 degrees of freedom at ``level``: ``-2 ln(1 - level)``
        (9.21 at 0.99, 5.99 at 0.95)."""
        return -2.0 * math.log(1.0 - self.level)
