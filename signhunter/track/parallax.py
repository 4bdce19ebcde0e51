"""Where a sign that stands still can be seen from the next camera: the parallax gate.

A sign does not move. Seen from two camera positions ``d`` metres apart, the directions from
the cameras to it (azimuths, clockwise from north) differ by the angle the baseline subtends at
the sign, and by the law of sines that angle ``g`` has ``sin g <= d / r`` for ``r`` the farther
of the two ranges (the triangle camera A, camera B, sign: ``sin g / d = sin A / |BP| = sin B /
|AP|``). A pair of detections whose azimuths differ by more cannot be one sign, whatever the
network makes of their crops.

The detections give each azimuth and range from the camera's recorded pose to the predicted
position of the sign (``lat``, ``lon``), so both carry the errors of the survey: the GPS step
between two frames (``slack_m`` is added to ``d``), the range read from a box's size (each
range is taken at ``range_factor`` of its estimate, so a range overestimated twofold still
holds) and the compass and the box (``tolerance_deg`` on the angle). The pair is allowed where

    |azimuth_b - azimuth_a| <= asin(min(1, (d + slack_m) / (range_factor * max(r_a, r_b))))
                               + tolerance_deg [+ |heading_b - heading_a|]

and forbidden otherwise (its cost is set to infinity: over any cutoff, so neither
:func:`signhunter.assignment.assign` nor the assembly repair ever pairs it). Near signs and
long baselines allow any angle (the ``asin`` reaches 90 degrees); what the gate refuses is the
far sign seen from a car standing or creeping whose box jumped to a sign elsewhere in the
image, the identity switches of a standing car in a town (docs/tracker.md, "The parallax
gate"). The defaults (``TrackConfig.parallax_*``) were read off the validation worlds' truth,
not tuned on a score: of the 7193 pairs of true detections of one sign one to three frames
apart in data/val-val7, none is refused.

The bracketed term counts where the recorded heading changed by more than
``heading_jump_deg``. Every azimuth a camera reports turns with its compass, and a large
change is a turn or the compass jumping, which the gate cannot tell apart from a move of the
sign: a phone's compass jumped 25 degrees between two consecutive frames of the Lund
photographs (docs/results.md, "Another country"), and without the term the stop sign seen in
both, its box at the same place in the image, would be refused. Smaller changes are taken as
the camera's own turn, so where the car stands or drives straight the bound stays tight. On
data/val-val7 the term changes no track; the same truth pairs as above then lie at least 3.5
degrees inside the bound.
"""

from __future__ import annotations

import numpy as np

from signhunter.geo import angle_diff_deg, local_en
from signhunter.track.features import DetArrays


def azimuth_range(d: DetArrays) -> tuple[np.ndarray, np.ndarray]:
    """Each detection's azimuth (degrees clockwise from north) and range (metres) from its own
    camera to its predicted sign position."""
    east, north = local_en(d.cam_lat, d.cam_lon, d.lat, d.lon)
    return np.degrees(np.arctan2(east, north)), np.hypot(east, north)


def parallax_excess(
    a: DetArrays, b: DetArrays, slack_m: float, range_factor: float, heading_jump_deg: float
) -> np.ndarray:
    """(len(a), len(b)) degrees by which each pair's change of azimuth exceeds what a sign
    standing still allows (module docstring, without the tolerance); negative is inside. A
    recorded heading change over ``heading_jump_deg`` is allowed on top, whole."""
    az_a, r_a = azimuth_range(a)
    az_b, r_b = azimuth_range(b)
    east, north = local_en(
        a.cam_lat[:, None], a.cam_lon[:, None], b.cam_lat[None, :], b.cam_lon[None, :]
    )
    baseline = np.hypot(east, north) + slack_m
    far = range_factor * np.maximum(r_a[:, None], r_b[None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(far > 0, baseline / far, 1.0)
    allowed = np.degrees(np.arcsin(np.clip(ratio, 0.0, 1.0)))
    jump = np.abs(angle_diff_deg(b.heading[None, :], a.heading[:, None]))
    allowed = allowed + np.where(jump > heading_jump_deg, jump, 0.0)
    return np.abs(angle_diff_deg(az_b[None, :], az_a[:, None])) - allowed


def with_parallax(
    cost: np.ndarray,
    a: DetArrays,
    b: DetArrays,
    slack_m: float,
    range_factor: float,
    tolerance_deg: float,
    heading_jump_deg: float,
) -> np.ndarray:
    """``cost`` (a x b) with every pair the gate refuses set to infinity (never paired)."""
    cost = np.asarray(cost, np.float64)
    if not cost.size:
        return cost
    refused = parallax_excess(a, b, slack_m, range_factor, heading_jump_deg) > tolerance_deg
    return np.where(refused, np.inf, cost)
