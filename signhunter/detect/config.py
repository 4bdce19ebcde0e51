"""The detector's configurations: one frozen dataclass per concern, defaults declared once here.

:class:`DetectorConfig` is the network (saved with the weights), :class:`TrainConfig` the
training run, :class:`DetectConfig` the inference stage. The CLI maps its options onto these
fields and never repeats a default.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from signhunter.errors import ConfigError, unknown_name

LOSSES = ("fle", "fl")
# The class list of a class-agnostic detector: every annotation is trained as this one class,
# and a crop classifier (signhunter.detect.classifier) names the class afterwards.
AGNOSTIC = ("sign",)
# every box down to this det_score x sign_score is a survey's sightings (run's
# sightings.parquet, signhunter.detect.sightings): chosen with changes' evidence_score on the
# two-year worlds of seeds 6200 and 6300 (docs/changes.md, "Seen again")
DEFAULT_SIGHTINGS_THRESHOLD = 0.1


def _from_dict(cls, data: dict, what: str, tuple_keys: tuple[str, ...]):
    """``cls(**data).validate()`` for a config read back from JSON: unknown keys (another
    version) raise ConfigError; JSON lists become the tuples the frozen config holds."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"unknown {what} configuration key(s): {', '.join(unknown)}")
    values = dict(data)
    for key in tuple_keys:
        if key in values:
            values[key] = tuple(values[key])
    return cls(**values).validate()


NORMS = ("batch", "group", "frozen")


PRECISIONS = ("fp32", "fp16", "bf16")  # DetectConfig.precision


@dataclass(frozen=True)
class DetectorConfig:
    """GPS-RetinaNet's shape. Pixel sizes are in network-input pixels (after ``input_scale``).

    ``input_scale`` is the fixed factor images are resized by before the backbone, the same for
    full frames and for training crops, so a crop is seen at exactly the scale of the frame it
    was cut from. The offsets (metres) never change with it.
    """

    classes: tuple[str, ...] = ()
    backbone: str = "resnet18_fpn"
    fpn_channels: int = 128
    min_level: int = 3  # P3 (stride 8): far signs are 6-10 px tall at 1920x1080
    max_level: int = 7
    anchor_sizes: tuple[int, ...] = (12, 24, 48, 96, 192)  # one base size per level
    scales_per_octave: int = 1
    aspect_ratios: tuple[float, ...] = (0.5, 1.0, 2.0)  # height / width
    head_convs: int = 2
    head_norm: str = "group"
    backbone_norm: str = "batch"
    input_scale: float = 1.0
    loss: str = "fle"  # classification loss: "fle" (paper, Gamma = exp(1 - p_t)) or "fl" (gamma 2)
    focal_gamma: float = 2.0  # FL only
    focal_alpha: float = 0.25  # class balance of RetinaNet; < 0 disables it
    box_loss: str = "smooth_l1"
    gps_scale: float = 20.0  # learning-time normalisation of offsets: target = metres / gps_scale
    gps_weight: float = 1.0
    coord_channels: bool = True  # CoordConv input of the GPS subnet (absolute image position)
    target_transform: str = "spherical"  # position -> offset for the training targets
    fg_iou_thresh: float = 0.5
    bg_iou_thresh: float = 0.4
    score_thresh: float = 0.05  # candidates kept before NMS (detect applies its own threshold)
    nms_thresh: float = 0.5
    detections_per_img: int = 100
    topk_candidates: int = 1000
    pretrained: str | None = None  # None (from scratch) or "coco"

    @property
    def num_levels(self) -> int:
        return self.max_level - self.min_level + 1

    @property
    def num_anchors(self) -> int:
        return self.scales_per_octave * len(self.aspect_ratios)

    def __post_init__(self) -> None:  # checked on construction, as every stage's config
        self.validate()

    def validate(self) -> DetectorConfig:
        if self.loss not in LOSSES:
            raise unknown_name("classification loss", self.loss, LOSSES)
        for name in ("head_norm", "backbone_norm"):
            if getattr(self, name) not in NORMS:
                raise unknown_name(name.replace("_", " "), getattr(self, name), NORMS)
        if not 2 <= self.min_level <= 3 or not 5 <= self.max_level <= 7:
            raise ConfigError(
                f"levels P{self.min_level}-P{self.max_level}: expected min_level 2 or 3 and "
                "max_level 5, 6 or 7"
            )
        if len(self.anchor_sizes) != self.num_levels:
            raise ConfigError(
                f"anchor_sizes has {len(self.anchor_sizes)} entries for {self.num_levels} levels "
                f"(P{self.min_level}-P{self.max_level}); expected one base size per level"
            )
        if not 0.05 <= self.input_scale <= 4.0:
            raise ConfigError(f"input_scale {self.input_scale}: expected 0.05 to 4")
        if self.fpn_channels < 4 or self.head_convs < 0:
            raise ConfigError("fpn_channels must be >= 4 and head_convs >= 0")
        if self.pretrained not in (None, "coco"):
            raise unknown_name("pretrained weights", str(self.pretrained), ("coco",))
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> DetectorConfig:
        """Inverse of :meth:`to_dict`; unknown keys (another version) raise ConfigError."""
        return _from_dict(cls, data, "detector", ("classes", "anchor_sizes", "aspect_ratios"))


def _paper() -> DetectorConfig:
    # the paper's configuration: torchvision's RetinaNet ResNet-50 FPN (v2: GroupNorm heads),
    # 256 channels, 3 scales x 3 ratios = 9 anchors from 32 px, 4-conv subnets, FLe
    sizes = (32, 64, 128, 256, 512)
    return DetectorConfig(
        backbone="resnet50_fpn_v2",
        fpn_channels=256,
        min_level=3,
        max_level=7,
        anchor_sizes=sizes,
        scales_per_octave=3,
        aspect_ratios=(0.5, 1.0, 2.0),
        head_convs=4,
        loss="fle",
    )


PRESETS: dict[str, DetectorConfig] = {
    "default": DetectorConfig(),
    "paper": _paper(),
}


def preset(name: str, **overrides) -> DetectorConfig:
    """A named configuration with some fields replaced; unknown name -> 'expected one of ...'."""
    try:
        base = PRESETS[name]
    except KeyError:
        raise unknown_name("detector preset", name, PRESETS) from None
    return dataclasses.replace(base, **overrides).validate()


@dataclass(frozen=True)
class TrainConfig:
    """One training run. ``crop`` = (width, height) of training views cut from the frames at
    native scale; ``None`` trains on whole frames."""

    steps: int = 3000
    batch_size: int = 8
    lr: float = 1e-3  # from scratch; the paper fine-tunes COCO weights at 1e-4
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    crop: tuple[int, int] | None = (384, 384)
    positive_fraction: float = 0.8  # share of crops centred near an annotated sign
    flip: bool = True  # mirrored views with left_m negated (see data.py)
    colour_jitter: float = 0.2
    test_fraction: float = 0.2
    split_radius_m: float = 50.0  # segments whose tracks come this close are kept together
    checkpoint_every: int = 200
    num_workers: int = 0
    device: str = "cpu"
    threads: int | None = 1
    seed: int = 0
    max_grad_norm: float = 10.0
    eval_frames: int = 200  # test frames scored at the end (mAP, GPS error)
    # box-only sets (no GPS): their views are rescaled log-uniformly within this range (sizes
    # vary; no metres to keep true), and they are split in blocks of consecutive images
    # (neighbouring frames of one drive show the same place)
    box_scale_range: tuple[float, float] = (0.6, 1.6)
    block_frames: int = 50
    init: str | None = None  # a model folder whose weights the run starts from

    def __post_init__(self) -> None:  # checked on construction, as every stage's config
        self.validate()

    def validate(self) -> TrainConfig:
        if self.steps < 1 or self.batch_size < 1:
            raise ConfigError("steps and batch_size must be >= 1")
        if not 0.0 <= self.test_fraction < 1.0:
            raise ConfigError(f"test_fraction {self.test_fraction}: expected 0 <= f < 1")
        if self.crop is not None and min(self.crop) < 32:
            raise ConfigError(f"crop {self.crop}: expected at least 32x32 pixels")
        lo, hi = self.box_scale_range
        if not 0 < lo <= hi:
            raise ConfigError(f"box_scale_range {self.box_scale_range}: expected 0 < low <= high")
        if self.block_frames < 1:
            raise ConfigError(f"block_frames {self.block_frames}: expected >= 1")
        return self


@dataclass(frozen=True)
class DetectConfig:
    """The ``detect`` stage: batching, decoding workers, the score cut, the offsets' source and
    the transform.

    ``offsets``: ``network`` (the GPS subnet's, the paper's), ``size`` (the pinhole size prior
    of ``range.json`` alone), ``fused`` (both by inverse variance, the bearing from the box
    column; :mod:`signhunter.detect.ranging`), ``auto`` (fused when the model folder has a range
    model, else network).
    """

    # chosen with the condense defaults on the shipped detector's held-out segments (end-to-end
    # F1 0.77 against 0.75 at 0.4, docs/results.md): 0.4 kept twice the false detections (315
    # against 155) for a quarter more true ones (542 against 434)
    score_threshold: float = 0.5
    transform: str = "spherical"
    offsets: str = "auto"
    batch_size: int = 2
    num_workers: int = 2
    chunk_frames: int = 64  # frames per resumable part file
    device: str = "cpu"
    threads: int | None = None
    # photographs without a camera pose: boxes, labels and scores; offsets and positions null
    boxes_only: bool = False
    # what runs the dense part (backbone, FPN, heads): auto, torch, onnx, openvino or onnx-int8
    # (signhunter.detect.runtime; auto: openvino on the CPU where installed, else torch);
    # anchors, NMS, the classifier and the offsets stay in torch
    runtime: str = "auto"
    # the torch runtime's arithmetic: fp32, or mixed precision under torch.autocast (fp16 on a
    # GPU, bf16 on a GPU or the CPU); the head outputs are decoded in float32 either way
    precision: str = "fp32"
    # the survey's camera (signhunter.detect.camera): a camera.json, else a horizontal field of
    # view in degrees, else each segment's EXIF, else the trained camera (65 deg across the width)
    camera_file: str | None = None
    hfov_deg: float | None = None

    def __post_init__(self) -> None:  # checked on construction, as every stage's config
        self.validate()

    def validate(self) -> DetectConfig:
        from signhunter.geo import get_transform

        if self.camera_file is not None and self.hfov_deg is not None:
            raise ConfigError("give the camera as --camera FILE or --hfov DEG, not both")
        if self.hfov_deg is not None and not 1.0 <= self.hfov_deg <= 179.0:
            raise ConfigError(f"--hfov {self.hfov_deg:g}: expected degrees between 1 and 179")

        get_transform(self.transform)
        from signhunter.detect.ranging import OFFSET_SOURCES

        if self.offsets not in OFFSET_SOURCES:
            raise unknown_name("offset source", self.offsets, OFFSET_SOURCES)
        from signhunter.detect.runtime import runtime_by_name

        runtime_by_name(self.runtime)
        if self.precision not in PRECISIONS:
            raise unknown_name("precision", self.precision, PRECISIONS)
        if not 0.0 <= self.score_threshold <= 1.0:
            raise ConfigError(f"score threshold {self.score_threshold}: expected 0 to 1")
        if self.batch_size < 1 or self.chunk_frames < 1 or self.num_workers < 0:
            raise ConfigError("batch size and chunk size must be >= 1, workers >= 0")
        return self


@dataclass(frozen=True)
class ClassifierConfig:
    """The crop classifier that names the class of a class-agnostic detector's box (saved with
    its weights in ``classifier.json``).

    A crop is the square of side ``max(w, h) * (1 + 2 * context)`` around the box centre,
    resampled to ``crop_px`` x ``crop_px``; ``widths`` are the channels of the conv blocks
    (conv3x3 + BN + ReLU each, 2x2 max-pooling between them), then global average pooling and a
    linear layer to ``len(classes)``.
    """

    classes: tuple[str, ...] = ()
    crop_px: int = 40
    context: float = 0.15
    widths: tuple[int, ...] = (32, 64, 128, 128)
    dropout: float = 0.1
    # a second head that refines the detector's box from the crop (x1, y1, x2, y2 as shares of
    # the crop square, from the last feature map flattened): a truer box height is a truer range
    # for the size prior (detect.ranging). False for classifiers trained before it existed.
    box_head: bool = False

    @property
    def feature_px(self) -> int:
        """Side of the last feature map: crop_px halved at each of the len(widths) - 1 pools."""
        return self.crop_px // 2 ** (len(self.widths) - 1)

    def __post_init__(self) -> None:  # checked on construction, as every stage's config
        self.validate()

    def validate(self) -> ClassifierConfig:
        if not 8 <= self.crop_px <= 256:
            raise ConfigError(f"crop size {self.crop_px} px: expected 8 to 256")
        if not 0.0 <= self.context <= 1.0:
            raise ConfigError(f"crop context {self.context}: expected 0 to 1 (share of the box)")
        if not self.widths or min(self.widths) < 1:
            raise ConfigError("classifier widths: expected one or more positive channel counts")
        if self.box_head and self.feature_px < 1:
            raise ConfigError(
                f"a box head needs a feature map: crop {self.crop_px} px halved "
                f"{len(self.widths) - 1} times is empty"
            )
        if self.crop_px < 2 ** (len(self.widths) - 1):
            raise ConfigError(
                f"crop size {self.crop_px} px is too small for {len(self.widths)} blocks "
                f"({len(self.widths) - 1} poolings need at least {2 ** (len(self.widths) - 1)} px)"
            )
        if not 0.0 <= self.dropout < 1.0:
            raise ConfigError(f"dropout {self.dropout}: expected 0 <= p < 1")
        if len(set(self.classes)) != len(self.classes):
            raise ConfigError("the classifier's class list has duplicates")
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> ClassifierConfig:
        """Inverse of :meth:`to_dict`; unknown keys (another version) raise ConfigError."""
        return _from_dict(cls, data, "classifier", ("classes", "widths"))


@dataclass(frozen=True)
class ClassifierTrainConfig:
    """One classifier training run. The split (``test_fraction``, ``split_radius_m``, ``seed``)
    must be the detector's, so that no test segment of the detector is trained on here; the CLI
    takes it from the detector's ``config.json`` when it is not given."""

    epochs: int = 30  # 12: test top-1 0.767 on known classes, 30: 0.854 (docs/detector.md)
    batch_size: int = 64
    lr: float = 2e-3
    weight_decay: float = 5e-4
    label_smoothing: float = 0.1
    balance_power: float = 0.5  # draw probability ~ count(class) ** -power (the heavy tail)
    centre_jitter: float = 0.10  # box centre moved by up to this share of the box's w / h
    size_jitter: float = 0.15  # crop side scaled by 1 +- this (the detector's box noise)
    colour_jitter: float = 0.25  # brightness / contrast
    blur_prob: float = 0.3
    jpeg_prob: float = 0.4
    # rendered catalogue faces added a class (0: real crops only); 20: test top-1 0.934 against
    # 0.731 without, on the pilot of docs/detector.md
    renders_per_class: int = 20
    # the "not a sign" class (classifier.BACKGROUND): trained on random patches of the training
    # frames, rendered look-alikes and, given a detections table, the detector's own false
    # positives (hard negatives); drawn for ``background_share`` of each batch
    background: bool = True
    distractors_per_kind: int = 40  # rendered look-alikes (synth.distractors) a kind
    negative_iou: float = 0.1  # a detection overlapping no annotation more than this is negative
    max_negatives: int = 6000  # mined negatives kept (the highest-scoring)
    negative_min_score: float = 0.2  # mined negatives the detector scored at least this
    background_share: float = 0.25
    refine_boxes: bool = True  # train the box head (ClassifierConfig.box_head)
    box_weight: float = 5.0  # of its smooth-L1 loss beside the cross-entropy
    test_fraction: float = 0.2
    split_radius_m: float = 50.0
    seed: int = 0
    block_frames: int = 50  # box-only sets are split in blocks, as the detector's (TrainConfig)
    threads: int | None = 1

    def __post_init__(self) -> None:  # checked on construction, as every stage's config
        self.validate()

    def validate(self) -> ClassifierTrainConfig:
        if self.epochs < 1 or self.batch_size < 1:
            raise ConfigError("epochs and batch_size must be >= 1")
        if not 0.0 <= self.test_fraction < 1.0:
            raise ConfigError(f"test_fraction {self.test_fraction}: expected 0 <= f < 1")
        if not 0.0 <= self.centre_jitter <= 0.5 or not 0.0 <= self.size_jitter <= 0.5:
            raise ConfigError("centre and size jitter: expected 0 to 0.5")
        if self.lr <= 0:
            raise ConfigError(f"learning rate {self.lr}: expected > 0")
        if self.renders_per_class < 0 or self.distractors_per_kind < 0 or self.max_negatives < 0:
            raise ConfigError("renders_per_class, distractors_per_kind, max_negatives: >= 0")
        if not 0.0 <= self.negative_iou < 0.5:
            raise ConfigError(f"negative_iou {self.negative_iou}: expected 0 <= iou < 0.5")
        if not 0.0 < self.background_share < 1.0:
            raise ConfigError(f"background_share {self.background_share}: expected 0 < s < 1")
        return self
