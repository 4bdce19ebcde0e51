"""The tracker's configurations: one frozen dataclass per concern, defaults declared once here.

``TrackConfig`` is the ``track`` stage (method, cutoff, how long a track may wait),
``SimilarityConfig`` the similarity network's architecture and input scaling (stored with the
model), ``SimilarityTrainConfig`` the training run (``signhunter train similarity``).
The CLI maps its options onto these fields; it declares no default of its own.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

from signhunter.errors import ConfigError


@dataclass(frozen=True)
class TrackConfig:
    """The ``track`` stage.

    ``cutoff``: a pair whose cost is over it is never joined (the paper's 0.7, Methods,
    Multi-Object Tracker). ``max_gap``: how many frames in a row a track may be missed and still
    be continued (beyond the paper: at 1 fps one missed detection would otherwise split a sign
    into two tracks). ``gap_penalty``: added to the cost once per missed frame, so a track seen
    in the previous frame wins a tie against one that has been waiting.
    ``model_dir``: the similarity network (None: the shipped default).
    ``assemblies``: keep the signs of one post in the order they stood in earlier frames
    (:mod:`signhunter.track.assembly`; beyond the paper, its future work).
    ``stitch_radius_m``, ``stitch_gap``: a track's pieces within this distance and at most this
    many frames apart are joined after the segment is tracked (:mod:`signhunter.track.stitch`;
    0 m turns it off).
    ``motion_weight``, ``motion_support``: a pair's cost is lowered by ``motion_weight`` times
    the IoU of the tail's box, moved by the image's own motion since its frame, with the
    detection, where at least ``motion_support`` boxes agree on that motion
    (:mod:`signhunter.track.motion`; beyond the paper; a weight of 0 turns it off). Chosen
    on data/val, val2, val3 and val4 (docs/results.md, "The image's own motion in the
    tracker").
    ``parallax_gate``: refuse a pair whose change of azimuth a sign standing still cannot
    show from the two camera positions, within ``parallax_slack_m`` of GPS step,
    ``parallax_range_factor`` of the farther range and ``parallax_tolerance_deg``, and the
    whole recorded heading change where it is over ``parallax_heading_jump_deg`` (a turn or
    a compass's jump; :mod:`signhunter.track.parallax`; beyond the paper). Read off the
    validation worlds' truth (docs/results.md, "The parallax gate").
    ``high_score``: a detection whose "a sign is here" score (``det_score x sign_score``, the
    one ``detect --score-threshold`` cuts) is under it is *low*: it starts no track, and only
    continues a live track that the frame's other detections left unpaired, in a second
    pairing at ``low_cutoff`` (ByteTrack's two passes, Zhang et al., ECCV 2022; beyond the
    paper). A low detection left unpaired is dropped, and counted. 0 turns it off: every
    detection is high, as ``detect``'s own cut leaves them. ``low_backward``: also carry
    each track's start back through the low detections of the frames before it (a far sign
    scores low until it is near).
    """

    method: str = "learned"
    cutoff: float = 0.7
    max_gap: int = 2
    gap_penalty: float = 0.05
    model_dir: str | None = None
    assemblies: bool = True
    stitch_radius_m: float = 8.0
    stitch_gap: int = 10
    motion_weight: float = 1.0
    motion_support: int = 3
    parallax_gate: bool = True
    parallax_slack_m: float = 2.0
    parallax_range_factor: float = 0.5
    parallax_tolerance_deg: float = 3.0
    parallax_heading_jump_deg: float = 10.0
    high_score: float = 0.0
    low_cutoff: float = 0.7
    low_backward: bool = True
    geometric_scale_m: float = 25.0  # geometric baseline: distance that costs 1 on its own
    image_width: int = 1920  # box normalisation when the table has no width/height columns
    image_height: int = 1080
    batch_pairs: int = 65536  # most pairs in one forward pass of the network

    def __post_init__(self):
        if not 0.0 <= self.cutoff <= 1.0:
            raise ConfigError(f"cutoff must be in [0, 1], got {self.cutoff}")
        if self.max_gap < 0:
            raise ConfigError(f"max_gap must be >= 0, got {self.max_gap}")
        if self.gap_penalty < 0:
            raise ConfigError(f"gap_penalty must be >= 0, got {self.gap_penalty}")
        if not self.stitch_radius_m >= 0:
            raise ConfigError(f"stitch_radius_m must be >= 0, got {self.stitch_radius_m}")
        if self.stitch_gap < 0:
            raise ConfigError(f"stitch_gap must be >= 0, got {self.stitch_gap}")
        if not self.motion_weight >= 0:
            raise ConfigError(f"motion_weight must be >= 0, got {self.motion_weight}")
        if self.motion_support < 2:
            raise ConfigError(
                f"motion_support must be >= 2 (one box agrees with any translation), "
                f"got {self.motion_support}"
            )
        if not self.parallax_slack_m >= 0:
            raise ConfigError(f"parallax_slack_m must be >= 0, got {self.parallax_slack_m}")
        if not 0 < self.parallax_range_factor <= 1:
            raise ConfigError(
                f"parallax_range_factor must be in (0, 1], got {self.parallax_range_factor}"
            )
        if not self.parallax_tolerance_deg >= 0:
            raise ConfigError(
                f"parallax_tolerance_deg must be >= 0, got {self.parallax_tolerance_deg}"
            )
        if not self.parallax_heading_jump_deg >= 0:
            raise ConfigError(
                f"parallax_heading_jump_deg must be >= 0, got {self.parallax_heading_jump_deg}"
            )
        if not 0.0 <= self.high_score <= 1.0:
            raise ConfigError(f"high_score must be in [0, 1], got {self.high_score}")
        if not 0.0 <= self.low_cutoff <= 1.0:
            raise ConfigError(f"low_cutoff must be in [0, 1], got {self.low_cutoff}")
        if self.geometric_scale_m <= 0:
            raise ConfigError(f"geometric_scale_m must be > 0, got {self.geometric_scale_m}")


@dataclass(frozen=True)
class SimilarityConfig:
    """The similarity network (paper, Methods, Similarity Network; stored in ``config.json``).

    ``classes``: the class vocabulary; index ``len(classes)`` is "unknown" (a label the model
    never saw). ``embedding_dim`` 50, ``crop_size`` 32, ``grid`` 10, ``crop_features`` 32 and
    ``snapshot_features`` 8 are the paper's numbers. ``position_scale_m`` divides every metre
    input so that typical values are O(1).
    """

    classes: tuple[str, ...] = ()
    embedding_dim: int = 50
    crop_size: int = 32
    grid: int = 10
    crop_features: int = 32
    snapshot_features: int = 8
    hidden: tuple[int, ...] = (128, 64)
    position_scale_m: float = 50.0

    def __post_init__(self):
        object.__setattr__(self, "classes", tuple(str(c) for c in self.classes))
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        if len(set(self.classes)) != len(self.classes):
            raise ConfigError("similarity classes must be unique")
        for name in ("embedding_dim", "crop_size", "grid", "crop_features", "snapshot_features"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")

    @property
    def vocabulary(self) -> int:
        """Embedding rows: the classes plus one "unknown"."""
        return len(self.classes) + 1

    @property
    def snapshot_channels(self) -> int:
        """Depth of the grid snapshot: count, class one-hot (with unknown), forward, left."""
        return 1 + self.vocabulary + 2

    def to_dict(self) -> dict:
        d = asdict(self)
        d["classes"] = list(self.classes)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> SimilarityConfig:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})


@dataclass(frozen=True)
class SimilarityTrainConfig:
    """One training run of the similarity network (paper: BCE, Adam 0.01, 20 epochs, 80/10/10).

    ``max_gap``: positives are pairs of the same sign up to ``max_gap + 1`` frames apart, as the
    tracker asks the network about tracks that waited. ``copies``: how many independently
    corrupted copies of the annotations make pairs (each draws fresh detector noise).
    ``hard_negative_weight``: how many times a hard negative (same class within
    ``hard_radius_m``, or a sign of the same assembly) is repeated in the pair set.
    ``crop_dropout``: share of detections whose crop is zeroed, so the network can still decide
    on geometry when an image is missing (the tracker then feeds zero crops).
    """

    epochs: int = 20
    lr: float = 0.01
    batch_size: int = 256
    seed: int = 0
    split: tuple[float, float, float] = (0.8, 0.1, 0.1)
    max_gap: int = 2
    copies: int = 2
    hard_negative_weight: int = 2
    hard_radius_m: float = 30.0
    crop_dropout: float = 0.05
    persistent_noise: float = 0.0  # share of the position error a sign keeps (noise.apply_noise)
    num_threads: int = 0  # 0: leave torch's default
    model: SimilarityConfig = field(default_factory=SimilarityConfig)

    def __post_init__(self):
        if self.epochs < 1:
            raise ConfigError(f"epochs must be >= 1, got {self.epochs}")
        if self.lr <= 0:
            raise ConfigError(f"lr must be > 0, got {self.lr}")
        if self.batch_size < 1:
            raise ConfigError(f"batch_size must be >= 1, got {self.batch_size}")
        if len(self.split) != 3 or any(s < 0 for s in self.split) or sum(self.split) <= 0:
            raise ConfigError(f"split must be three non-negative shares, got {self.split}")
        if self.copies < 1:
            raise ConfigError(f"copies must be >= 1, got {self.copies}")
        if not 0.0 <= self.crop_dropout <= 1.0:
            raise ConfigError(f"crop_dropout must be in [0, 1], got {self.crop_dropout}")
        if not 0.0 <= self.persistent_noise <= 1.0:
            raise ConfigError(f"persistent_noise must be in [0, 1], got {self.persistent_noise}")
