"""What each stage records in the tables it writes, the same whichever way it is run.

``signhunter detect | track | condense | evaluate`` and ``signhunter run`` write their tables
with these dictionaries (the ``signhunter`` key of the Parquet metadata, docs/formats.md), so
a run folder and a shell pipeline over the same data hold the same tables. Each stage keeps
what the stage before it recorded (where the segments are, which model) and adds its own
settings under its own key.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

_OWN = ("table", "signhunter_version")  # written by write_table itself


def inherited(upstream: dict | None) -> dict:
    """The upstream table's metadata without the keys ``write_table`` writes afresh."""
    return {k: v for k, v in (upstream or {}).items() if k not in _OWN}


def detect_metadata(roots: dict, model_path, model_sha256: str, config, summary) -> dict:
    """``roots``: segment -> folder; ``model_path``: the model folder used (None: the shipped
    default); ``config``: the :class:`~signhunter.detect.config.DetectConfig`; ``summary``: the
    :class:`~signhunter.detect.stage.DetectSummary` (the offsets used, every skipped image)."""
    return {
        "stage": "detect",
        "segments": {name: str(Path(root).resolve()) for name, root in roots.items()},
        "model": str(Path(model_path).resolve()) if model_path is not None else "shipped default",
        "model_sha256": model_sha256,
        "transform": config.transform,
        "offsets": summary.offsets,
        "score_threshold": config.score_threshold,
        "boxes_only": config.boxes_only,
        "runtime": config.runtime,
        "precision": config.precision,
        # segment -> the camera the offsets assumed (signhunter.detect.camera.Camera.to_dict)
        "cameras": getattr(summary, "cameras", {}),
        "skipped_images": [p for p, _ in summary.skipped],
    }


def track_metadata(upstream: dict | None, config) -> dict:
    """The detections' metadata and the :class:`~signhunter.track.config.TrackConfig` used."""
    return dict(
        inherited(upstream),
        stage="track",
        track={
            "method": config.method,
            "cutoff": config.cutoff,
            "max_gap": config.max_gap,
            "assemblies": config.assemblies,
            "stitch_radius_m": config.stitch_radius_m,
            "stitch_gap": config.stitch_gap,
            "motion_weight": config.motion_weight,
            "motion_support": config.motion_support,
            "parallax_gate": config.parallax_gate,
            "high_score": config.high_score,
            "low_cutoff": config.low_cutoff,
            "low_backward": config.low_backward,
            "model": config.model_dir,
        },
    )


def condense_metadata(upstream: dict | None, config, source: str) -> dict:
    """The tracks' metadata, the :class:`~signhunter.condense.config.CondenseConfig` used and
    the tracks table's name (``source``: as given, or ``<stdin>``)."""
    return dict(inherited(upstream), stage="condense", condense=asdict(config), source=source)


def evaluate_metadata(config, source: str) -> dict:
    """The matches table's: the :class:`~signhunter.evaluate.config.EvaluateConfig` used and
    the signs table's name."""
    return {
        "stage": "evaluate",
        "radius_m": config.radius_m,
        "match_class": config.match_class,
        "label_cost_m": config.label_cost_m,
        "source": source,
    }
