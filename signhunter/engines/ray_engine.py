"""The ray engine: ``detect`` through Ray Data, tracking and condensing as Ray tasks.

Detection: the frames table's rows (image paths, camera poses, sizes), one block per segment
job (:func:`~signhunter.engines.segment_work.plan_jobs`), go through ``map_batches`` to a fixed
pool of :class:`DetectActor` (``concurrency=N``, ``num_cpus`` / ``num_gpus`` per actor). Each
actor loads the model once from the model folder with signhunter's own loader (it is sent the
folder's path, never a model), decodes its frames' images itself and answers one row per job:
the job's part as Parquet bytes and its skipped images. The driver writes each part as it
arrives into the same kind of work folder as the local engine (``part-NNNNNN`` per segment,
under a run key of its own: the local key and the segment plan), so a killed run or a lost
worker resumes with the finished segments reused. A job whose actor dies is retried by Ray Data
on a restarted actor; should the run fail all the same, it stops with one
:class:`~signhunter.errors.WorkStopped` line and the next call resumes. The parts in job order
are the local engine's, so the table is the local one, byte for byte.

``track`` and ``condense`` run each segment as one Ray task of the stage function itself and
renumber the ids the stages number across the table (:mod:`.segment_work`).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import pandas as pd

from signhunter.engines import EngineConfig
from signhunter.engines import segment_work as sw
from signhunter.engines.local import LocalEngine
from signhunter.errors import ConfigError, SignhunterError, WorkStopped
from signhunter.stages import StageResult


class DetectActor:
    """One model per actor, loaded from its folder once; ``__call__`` runs the jobs of a batch
    of job rows (normally one job) and answers a row per job."""

    def __init__(self, model_dir, config, cameras, device: str, threads: int):
        import torch

        from signhunter.detect.camera_offsets import offsets_function
        from signhunter.detect.runtime import load_runtime
        from signhunter.detect.weights import load_model

        torch.set_num_threads(threads)
        model, info = load_model(model_dir, device=device)
        self.dense = load_runtime(
            config.runtime, model, info.path, threads, device, precision=config.precision
        )
        model.detector.score_thresh = config.score_threshold  # as detect() sets it
        self.model, self.config, self.device = model, config, device
        self.offsets_of = offsets_function(config, model.range_model, cameras)

    def __call__(self, rows: pd.DataFrame) -> pd.DataFrame:
        answers = []
        for job, group in rows.groupby("job", sort=True):
            t0 = time.perf_counter()
            part, skipped = sw.run_job(
                self.model, self.dense, group, self.config, self.offsets_of, self.device
            )
            own = int(group.loc[group["own"], "row"].nunique())
            seconds = time.perf_counter() - t0
            answers.append(sw.result_row(int(job), own, part, skipped, os.getpid(), seconds))
        return pd.concat(answers, ignore_index=True)


def segment_run_key(frames, model_id, config, classes, cameras) -> str:
    """The local engine's run key with the segment plan: parts of one engine are never taken
    for the other's."""
    from signhunter.detect.parts import run_key

    base = run_key(frames, model_id, config, classes, cameras)
    plan = json.dumps(["segments", config.batch_size])
    return hashlib.sha256(f"{base} {plan}".encode()).hexdigest()


class RayEngine(LocalEngine):
    """``detect_survey``, ``track`` and ``condense`` on a Ray cluster (module docstring); the
    public methods and their defaults are the local engine's."""

    name = "ray"

    def __init__(self, config: EngineConfig | None = None):
        super().__init__(config or EngineConfig(name="ray"))
        self.actor_seconds: dict[int, float] = {}  # segment job -> its time in an actor
        from signhunter.engines.ray_cluster import check_address, require_ray

        ray = require_ray()  # the missing extra is one line before any work
        if self.config.address is not None and not ray.is_initialized():
            check_address(self.config.address)  # and a head that does not answer

    def session(self):
        """One connection for several stages (``run``): the cluster reached, or the private
        one started, once; each stage's own connection then finds it."""
        from signhunter.engines.ray_cluster import connected

        return connected(self.config.address)

    # ------------------------------------------------------------------ detect
    def _detect(self, survey, model_dir, config, work_dir, progress, on_export) -> StageResult:
        from dataclasses import replace

        from signhunter.detect import parts as pf
        from signhunter.detect.camera_offsets import detect_setup
        from signhunter.detect.runtime import export_id, load_runtime, resolve_runtime
        from signhunter.detect.stage import DetectSummary, finish, reader_skips
        from signhunter.detect.weights import load_model, model_fingerprint
        from signhunter.metadata import detect_metadata

        # the actors run what the driver resolved (auto: openvino here on the CPU, else torch)
        runtime = resolve_runtime(config.runtime, self.config.actor_device, config.precision)
        config = replace(config, runtime=runtime)
        if self.config.actor_device == "cuda":
            if config.runtime != "torch":
                raise ConfigError(
                    f"--runtime {config.runtime} runs on the CPU: use --actor-device cpu "
                    "(or --runtime torch)"
                )
            config = replace(config, device="cuda")
        model, info = load_model(model_dir)  # here for its classes, offsets and a bad folder
        model_id, export = model_fingerprint(info.path), ""
        if config.runtime != "torch":  # the export made once here (a mismatched one refused)
            dense = load_runtime(
                config.runtime, model, info.path, 1, "cpu", on_export, config.precision
            )
            export = export_id(dense)  # in the run key: the parts of one export only
        frames, roots = survey.frames.reset_index(drop=True), survey.roots
        config, cameras = detect_setup(frames, roots, model, config)
        classes, two_stage = model.classes, model.two_stage
        del model
        paths = [
            str(Path(roots[s]) / im)
            for s, im in zip(frames["segment"], frames["image"], strict=True)
        ]
        jobs = sw.plan_jobs(frames, config)
        results: dict[int, tuple[pd.DataFrame, list]] = {}
        if work_dir is not None:
            work_dir = Path(work_dir)
            key = segment_run_key(frames, pf.run_key_id(model_id, export), config, classes, cameras)
            pf.prepare_work_dir(work_dir, key)
            for job in jobs:
                part = pf.load_part(work_dir, job.index, sw.own_paths(paths, job))
                if part is not None:
                    results[job.index] = part
        reused = len(results)
        n = len(frames)
        count = {"frames": sum(jobs[j].frames for j in results)}
        count["dets"] = sum(len(results[j][0]) for j in results)
        if progress is not None and reused:
            progress(count["frames"], n, f"{count['dets']} detections")

        def arrived(job, part, skipped):
            results[job.index] = (part, skipped)
            if work_dir is not None:
                pf.save_part(work_dir, job.index, part, skipped, sw.own_paths(paths, job))
            count["frames"] += job.frames
            count["dets"] += len(part)
            if progress is not None:
                progress(count["frames"], n, f"{count['dets']} detections")

        pending = [job for job in jobs if job.index not in results]
        if pending:
            model_arg = sw.model_dir_arg(model_dir)
            self._detect_jobs(frames, paths, pending, model_arg, config, cameras, arrived)
        ordered = [results[j.index][0] for j in jobs if len(results[j.index][0])]
        parts = pd.concat(ordered, ignore_index=True) if ordered else pd.DataFrame()
        skipped = [s for j in jobs for s in results[j.index][1]]
        table = finish(parts, config.transform, two_stage, config.boxes_only)
        read_skipped = reader_skips(survey.problems)
        summary = DetectSummary(
            frames=n,
            detections=len(table),
            skipped=read_skipped + skipped,
            reused_chunks=reused,
            offsets="none" if config.boxes_only else config.offsets,
            runtime=config.runtime,
            camera="" if config.boxes_only else cameras.describe(),
            cameras=cameras.metadata(),
        )
        model_path = None if model_dir is None else info.path
        meta = detect_metadata(roots, model_path, model_id, config, summary)
        if export:
            meta["runtime_export_sha256"] = export
        return StageResult("detect", table, summary, meta)

    def _detect_jobs(self, frames, paths, pending, model_dir, config, cameras, arrived):
        """Run ``pending`` jobs on the actor pool; ``arrived(job, part, skipped)`` per answer."""
        from signhunter.engines.ray_cluster import connected

        by_index = {job.index: job for job in pending}
        with connected(self.config.address) as ray:
            actors = self._pool_size(ray, len(pending))
            gpu = self.config.actor_device == "cuda"
            ds = ray.data.from_pandas([sw.job_rows(frames, paths, job) for job in pending])
            out = ds.map_batches(
                DetectActor,
                batch_size=None,  # a block is a job: one segment per call
                batch_format="pandas",
                fn_constructor_args=(
                    model_dir,
                    config,
                    cameras,
                    "cuda" if gpu else "cpu",
                    self.config.actor_threads,
                ),
                concurrency=actors,
                num_cpus=self.config.actor_threads,
                num_gpus=1 if gpu else 0,
            )
            rows, done = iter(out.iter_rows()), 0
            while True:
                try:
                    row = next(rows)
                except StopIteration:
                    break
                except Exception as err:  # Ray's own: an actor lost for good, a node gone
                    cause = _signhunter_cause(err)
                    if cause is not None:
                        raise cause from None
                    raise WorkStopped(
                        f"the Ray run stopped ({_first_line(err)}); {done} of {len(pending)} "
                        "segments done; run the same command again to resume"
                    ) from None
                job = by_index.pop(int(row["job"]), None)
                if job is None:  # a job answered twice (a retried one): the first is kept
                    continue
                if row["frames"] != job.frames:
                    raise WorkStopped(
                        f"a Ray actor answered {row['frames']} of segment {job.segment}'s "
                        f"{job.frames} frames; run the same command again to resume"
                    )
                skipped = [tuple(s) for s in json.loads(row["skipped"])]
                self.actor_seconds[job.index] = float(row["seconds"])
                arrived(job, sw.from_bytes(row["part"]), skipped)
                done += 1
        if by_index:
            raise WorkStopped(
                f"the Ray run ended with {len(by_index)} segment(s) unanswered; run the same "
                "command again to resume"
            )

    def _pool_size(self, ray, jobs: int) -> int:
        if self.config.actors is not None:
            return min(self.config.actors, jobs)
        res = ray.cluster_resources()
        if self.config.actor_device == "cuda":
            have = int(res.get("GPU", 0))
        else:
            have = int(res.get("CPU", 1) // self.config.actor_threads)
        return max(1, min(have, jobs))

    # ------------------------------------------------------------ track, condense
    def _track(self, detections, config, progress, source, upstream) -> StageResult:
        from signhunter.metadata import track_metadata
        from signhunter.track.stage import check_detections
        from signhunter.track.trackers import get_tracker

        checked = check_detections(detections, source)  # whole-table checks (repeated ids)
        segments = sw.split_segments(checked)
        if len(segments) < 2:
            return super()._track(detections, config, progress, source, upstream)
        tracker = get_tracker(config.method, config)  # a bad model folder fails here, once
        t0 = time.perf_counter()
        args = [(seg, config, source, upstream) for _, seg in segments]
        results = self._per_segment(_track_segment, args, progress, len(checked), "detections")
        table, summary = sw.merge_tracks(results, tracker.name, time.perf_counter() - t0)
        table.attrs = dict(checked.attrs)
        return StageResult("track", table, summary, track_metadata(upstream, config))

    def _condense(self, tracks, config, progress, source, upstream) -> StageResult:
        from signhunter.condense.confidence import load_confidence
        from signhunter.condense.inventory import load_inventory
        from signhunter.condense.label_confidence import load_label_confidence
        from signhunter.metadata import condense_metadata

        segments = sw.split_segments(tracks) if "segment" in tracks.columns else []
        if len(segments) < 2:
            return super()._condense(tracks, config, progress, source, upstream)
        load_confidence(config.confidence_model)  # a bad file fails here, before any task
        load_label_confidence(config.label_model)
        load_inventory()
        args = [(seg, config, source, upstream) for _, seg in segments]
        results = self._per_segment(_condense_segment, args, progress, len(segments), "segments")
        signs, summary = sw.merge_signs(results, config)
        return StageResult("condense", signs, summary, condense_metadata(upstream, config, source))

    def _per_segment(self, fn, args, progress, total, unit):
        """``fn(*a)`` for each ``a`` as Ray tasks; the results in ``args`` order."""
        from signhunter.engines.ray_cluster import connected

        with connected(self.config.address) as ray:
            task = ray.remote(num_cpus=1, max_retries=2)(fn)
            refs = [task.remote(*a) for a in args]
            done, out = 0, {}
            pending = list(refs)
            try:
                while pending:
                    ready, pending = ray.wait(pending, num_returns=1)
                    out[ready[0]] = ray.get(ready[0])
                    done += 1
                    if progress is not None:
                        progress(done, len(refs), f"{done} of {len(refs)} segments")
            except Exception as err:
                cause = _signhunter_cause(err)
                if cause is not None:
                    raise cause from None
                raise WorkStopped(f"a Ray task failed ({_first_line(err)})") from None
            return [out[r] for r in refs]


def _track_segment(detections, config, source, upstream):
    from signhunter.track.stage import track

    r = track(detections, config, source=source, upstream=upstream)
    return r.table, r.summary


def _condense_segment(tracks, config, source, upstream):
    from signhunter.condense.stage import condense

    return condense(tracks, config, source=source, upstream=upstream)


def _signhunter_cause(err: BaseException):
    """The signhunter error inside a Ray error (an actor's bad model, a bad input), or None."""
    seen = set()
    while err is not None and id(err) not in seen:
        seen.add(id(err))
        if isinstance(err, SignhunterError) and type(err).__module__.startswith("signhunter"):
            return err
        cause = getattr(err, "cause", None)
        err = cause if isinstance(cause, BaseException) else (err.__cause__ or err.__context__)
    return None


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__
