"""What every condense method shares: one track's detections, the estimate, the protocol.

A method is anything with a ``name`` and ``estimate(track, config) -> Estimate``
(:class:`Condenser`); the methods are looked up by name in :mod:`signhunter.condense.methods`,
and the stage (:mod:`signhunter.condense.stage`) builds the :class:`Track` views and the
``signs`` rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pandas as pd

from signhunter.condense.config import CondenseConfig


@dataclass(frozen=True)
class Track:
    """The detections of one track, ordered by frame (then by detection id), as float64 arrays.

    ``heading`` is degrees clockwise from north; ``forward``/``left`` the predicted camera-frame
    offset in metres (left positive); ``lat``/``lon`` the detection's own predicted position.
    """

    track_id: int
    segment: str
    frame: np.ndarray
    cam_lat: np.ndarray
    cam_lon: np.ndarray
    heading: np.ndarray
    forward: np.ndarray
    left: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    score: np.ndarray
    label: np.ndarray  # object array of str

    @classmethod
    def from_frame(cls, track_id: int, segment: str, df: pd.DataFrame) -> Track:
        """``df``: the rows of one track, with the ``tracks`` columns (any order)."""
        df = df.sort_values(["frame", "detection_id"], kind="stable")

        def f64(name: str) -> np.ndarray:
            return df[name].to_numpy(dtype=np.float64)

        return cls(
            track_id=int(track_id),
            segment=str(segment),
            frame=df["frame"].to_numpy(dtype=np.int64),
            cam_lat=f64("camera_lat"),
            cam_lon=f64("camera_lon"),
            heading=f64("camera_heading"),
            forward=f64("forward_m"),
            left=f64("left_m"),
            lat=f64("lat"),
            lon=f64("lon"),
            score=f64("score"),
            label=df["label"].to_numpy(dtype=object),
        )

    def __len__(self) -> int:
        return len(self.frame)

    @property
    def n_views(self) -> int:
        """Distinct camera frames that saw the sign (two detections of one frame are one view)."""
        return int(len(np.unique(self.frame)))

    @property
    def range_m(self) -> np.ndarray:
        """Predicted camera-to-sign distance of each detection."""
        return np.hypot(self.forward, self.left)

    @property
    def bearing_deg(self) -> np.ndarray:
        """Bearing of each detection's ray, clockwise from north.

        The offset (forward, left) points at ``heading - atan2(left, forward)``: left is
        counter-clockwise of the heading, bearings run clockwise.
        """
        return (self.heading + np.degrees(np.arctan2(-self.left, self.forward))) % 360.0


@dataclass(frozen=True)
class Estimate:
    """One sign from one track. ``fallback``: why the method fell back ("" when it did not)."""

    lat: float
    lon: float
    label: str
    fallback: str = ""


class Condenser(Protocol):
    name: str

    def estimate(self, track: Track, config: CondenseConfig) -> Estimate: ...
