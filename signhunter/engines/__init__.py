"""Engines: what runs the per-frame and per-segment work of ``detect`` and ``run``.

``local`` (:mod:`.local`) is this process, as the stages' own functions run it; ``ray``
(:mod:`.ray_engine`) spreads it over a Ray cluster through Ray Data: the frames as a dataset, a
pool of actors that each hold one model loaded from the model folder, one resumable part per
segment, and tracking and condensing as one Ray task per segment. Both give the same tables,
byte for byte (docs/scale.md). An engine has three methods, each returning the stage's
:class:`~signhunter.stages.StageResult`:

- ``detect_survey(survey, model_dir, config, work_dir=None, progress=None, on_export=None)``
- ``track(detections, config, progress=None, source=..., upstream=None)``
- ``condense(tracks, config, progress=None, source=..., upstream=None)``

``engine_by_name(name)`` is the registry; :func:`make_engine` builds one from an
:class:`EngineConfig`. Ray is an optional extra, imported only when the ray engine runs.
"""

from __future__ import annotations

from dataclasses import dataclass

from signhunter.errors import ConfigError, unknown_name

ENGINES = ("local", "ray")
ACTOR_DEVICES = ("cpu", "cuda")


@dataclass(frozen=True)
class EngineConfig:
    """Which engine runs the work and, for ``ray``, where and on what.

    ``address``: a running Ray cluster (``HOST:PORT`` of its head, ``ray://HOST:PORT``, or
    ``auto``); None starts a private one on this machine for the run. ``actors``: detection
    actors in the pool (None: the cluster's CPUs / ``actor_threads``, or its GPUs with
    ``actor_device`` cuda). ``actor_threads``: torch threads (and Ray CPUs) of each actor.
    """

    name: str = "local"
    address: str | None = None
    actors: int | None = None
    actor_device: str = "cpu"
    actor_threads: int = 1

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> EngineConfig:
        if self.name not in ENGINES:
            raise unknown_name("engine", self.name, ENGINES)
        if self.actor_device not in ACTOR_DEVICES:
            raise unknown_name("actor device", self.actor_device, ACTOR_DEVICES)
        if self.actors is not None and self.actors < 1:
            raise ConfigError(f"--actors {self.actors}: expected at least 1 actor")
        if self.actor_threads < 1:
            raise ConfigError(f"--actor-threads {self.actor_threads}: expected at least 1")
        return self


def engine_by_name(name: str):
    """The engine class called ``name``; an unknown name is a one-line ConfigError."""
    if name == "local":
        from signhunter.engines.local import LocalEngine

        return LocalEngine
    if name == "ray":
        from signhunter.engines.ray_engine import RayEngine

        return RayEngine
    raise unknown_name("engine", name, ENGINES)


def make_engine(config: EngineConfig | None = None):
    """The engine ``config`` names, built with it."""
    config = config or EngineConfig()
    return engine_by_name(config.name)(config)
