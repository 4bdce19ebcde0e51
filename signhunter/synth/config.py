"""The one configuration of the synthetic world, with its defaults declared once.

``signhunter synth`` maps its options onto these fields; everything else keeps the default
given here (``docs/synth.md`` gives the source of each value).
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, fields

from signhunter.errors import ConfigError, unknown_name

ENVIRONMENTS = ("town", "rural", "highway")
ENVIRONMENT_CHOICES = ENVIRONMENTS + ("mixed",)


@dataclass(frozen=True)
class SynthConfig:
    """Everything that decides a synthetic world; same config, same bytes."""

    segments: int = 3
    frames: int = 60
    seed: int = 0
    years: int = 1
    first_year: int = 2012
    width: int = 1920
    height: int = 1080
    environment: str = "mixed"
    # share of town / rural / highway segments in a "mixed" world: ARTS is mostly VTrans state
    # roads through towns and the country, fewer highways (paper, Datasets)
    mix: tuple[float, float, float] = (0.4, 0.4, 0.2)
    jpeg_quality: int = 90
    # camera: survey cameras on a roof rack (2.3 m), about a 65 degree horizontal field of view
    camera_height_m: float = 2.3
    hfov_deg: float = 65.0
    pitch_sd_deg: float = 0.4
    # annotation rules (like the dataset's: readable, facing, within 100 m)
    min_distance_m: float = 5.0
    max_distance_m: float = 100.0
    max_facing_deg: float = 70.0
    min_box_px: float = 8.0  # at 1080 rows; scaled with the image height
    min_visible_fraction: float = 0.5
    max_occluded_fraction: float = 0.5
    # recorded GPS and compass error (consumer survey GNSS: metres, drifting)
    gps_bias_m: float = 2.0
    gps_bias_tau_s: float = 60.0
    gps_jitter_m: float = 0.7
    heading_bias_deg: float = 1.5
    heading_bias_tau_s: float = 120.0
    heading_jitter_deg: float = 1.0
    # yearly inventory changes (per post, relative to the previous survey)
    p_removed: float = 0.08
    p_moved: float = 0.06
    p_replaced: float = 0.05
    p_added: float = 0.08
    moved_m: tuple[float, float] = (1.5, 6.0)
    render: bool = True
    # a folder of street photographs to draw the signs into (synth.backgrounds); None: the
    # flat-shaded world
    backgrounds: str | None = None

    def __post_init__(self):
        ints = {
            "segments": (1, 10_000),
            "frames": (1, 100_000),
            "years": (1, 50),
            "width": (64, 8192),
            "height": (48, 8192),
            "jpeg_quality": (1, 100),
        }
        for name, (lo, hi) in ints.items():
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise ConfigError(f"{name} must be between {lo} and {hi}, got {value}")
        if self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed}")
        if self.environment not in ENVIRONMENT_CHOICES:
            raise unknown_name("environment", self.environment, ENVIRONMENT_CHOICES)
        if len(self.mix) != len(ENVIRONMENTS) or min(self.mix) < 0 or sum(self.mix) <= 0:
            raise ConfigError(
                f"mix must be {len(ENVIRONMENTS)} non-negative weights "
                f"({'/'.join(ENVIRONMENTS)}) with a positive sum, got {self.mix}"
            )
        if not 20.0 <= self.hfov_deg <= 120.0:
            raise ConfigError(f"hfov_deg must be between 20 and 120, got {self.hfov_deg}")
        if not 0 < self.min_distance_m < self.max_distance_m:
            raise ConfigError("need 0 < min_distance_m < max_distance_m")
        for name in ("p_removed", "p_moved", "p_replaced", "p_added"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{name} must be a probability, got {getattr(self, name)}")

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height

    def to_dict(self) -> dict:
        d = asdict(self)
        d["moved_m"] = list(self.moved_m)
        d["mix"] = list(self.mix)
        return d

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


def parse_size(text: str) -> tuple[int, int]:
    """``"1920x1080"`` -> ``(1920, 1080)``; anything else is a one-line ConfigError."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise ConfigError(f"size must look like WIDTHxHEIGHT (e.g. 1920x1080), got {text!r}")
    return int(m.group(1)), int(m.group(2))


DEFAULTS = SynthConfig()
