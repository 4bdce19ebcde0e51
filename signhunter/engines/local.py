"""The local engine: every stage in this process, exactly as its own function runs it."""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path

import pandas as pd

from signhunter.engines import EngineConfig
from signhunter.stages import Progress, StageResult


def upstream_of(table: pd.DataFrame, upstream: dict | None) -> dict:
    """The metadata a stage reads its input's provenance from: ``upstream``, default the table's
    own (as the stage functions default it)."""
    if upstream is None:
        return dict(table.attrs.get("signhunter") or {})
    return upstream


class LocalEngine:
    """``detect_survey``, ``track`` and ``condense`` of the stages themselves.

    The public methods are every engine's (their defaults resolved here, once); another engine
    subclasses this one and overrides how the work runs: ``_detect``, ``_track``, ``_condense``.
    """

    name = "local"

    def __init__(self, config: EngineConfig | None = None):
        self.config = config or EngineConfig()

    def session(self):
        """What holds the engine's resources across several stages (nothing here)."""
        return nullcontext()

    def detect_survey(
        self,
        survey,
        model_dir: str | Path | None = None,
        config=None,
        work_dir: Path | None = None,
        progress: Progress | None = None,
        on_export=None,
    ) -> StageResult:
        from signhunter.detect.config import DetectConfig

        config = config or DetectConfig()
        return self._detect(survey, model_dir, config, work_dir, progress, on_export)

    def track(
        self,
        detections: pd.DataFrame,
        config=None,
        progress: Progress | None = None,
        source: str = "<detections>",
        upstream: dict | None = None,
    ) -> StageResult:
        from signhunter.track.config import TrackConfig

        config = config or TrackConfig()
        return self._track(detections, config, progress, source, upstream_of(detections, upstream))

    def condense(
        self,
        tracks: pd.DataFrame,
        config=None,
        progress: Progress | None = None,
        source: str = "<tracks>",
        upstream: dict | None = None,
    ) -> StageResult:
        from signhunter.condense.config import CondenseConfig

        config = config or CondenseConfig()
        return self._condense(tracks, config, progress, source, upstream_of(tracks, upstream))

    def _detect(self, survey, model_dir, config, work_dir, progress, on_export) -> StageResult:
        from signhunter.detect.stage import detect_survey

        return detect_survey(
            survey, model_dir, config, work_dir=work_dir, progress=progress, on_export=on_export
        )

    def _track(self, detections, config, progress, source, upstream) -> StageResult:
        from signhunter.track.stage import track

        return track(detections, config, progress=progress, source=source, upstream=upstream)

    def _condense(self, tracks, config, progress, source, upstream) -> StageResult:
        from signhunter.condense.stage import condense

        return condense(tracks, config, progress=progress, source=source, upstream=upstream)
