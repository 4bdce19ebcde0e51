"""The local engine: every stage in this process, exactly as its own function runs it."""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path

import pandas as pd

from signhunter.engines import EngineConfig
from signhunter.stages import Progress, StageResult


class LocalEngine:
    """``detect_survey``, ``track`` and ``condense`` of the stages themselves."""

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
        from signhunter.detect.stage import detect_survey

        return detect_survey(
            survey,
            model_dir,
            config or DetectConfig(),
            work_dir=work_dir,
            progress=progress,
            on_export=on_export,
        )

    def track(
        self,
        detections: pd.DataFrame,
        config=None,
        progress: Progress | None = None,
        source: str = "<detections>",
        upstream: dict | None = None,
    ) -> StageResult:
        from signhunter.track.config import TrackConfig
        from signhunter.track.stage import track

        return track(
            detections, config or TrackConfig(), progress=progress, source=source, upstream=upstream
        )

    def condense(
        self,
        tracks: pd.DataFrame,
        config=None,
        progress: Progress | None = None,
        source: str = "<tracks>",
        upstream: dict | None = None,
    ) -> StageResult:
        from signhunter.condense.stage import condense

        return condense(tracks, config, progress=progress, source=source, upstream=upstream)
