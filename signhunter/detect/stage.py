"""The ``detect`` stage: frames in, the ``detections`` table out.

Input contract: ``frames`` is a FRAMES table (one row per image; ``roots[segment] / image`` is the
file), ``model`` a :class:`~signhunter.detect.sign_detector.SignDetector` (or a detector alone)
whose ``classes`` names its labels. Images are decoded in DataLoader worker processes, and each
batch's dense part runs beside the rest of the previous batch (:mod:`signhunter.detect.overlap`).
Each kept detection gets its box in original pixels, its label string, score, predicted
camera-frame offset (metres) and, through ``geo.offset_to_position`` of the frame's camera pose,
its ``lat, lon``.

Resuming: with a ``work_dir`` the frames are cut into chunks of ``chunk_frames``; each finished
chunk is written there as a part file (:mod:`signhunter.detect.parts`). A later call with the
same frames, model and settings reuses the finished parts and detects only the rest; the caller
writes the merged table atomically and removes the folder.
An image that fails to decode is skipped, counted and named; the others are still detected.

Two stages: a class-agnostic detector composed with its crop classifier
(:class:`~signhunter.detect.sign_detector.SignDetector`, loaded with its folder by
``weights.load_model``) gets each frame's boxes cropped from the decoded image and classified in
one batch. ``det_score`` is the detector's "a sign is here"; ``sign_score`` the classifier's
agreement that the crop is a sign at all (1 - p(``classifier.BACKGROUND``); 1 for a classifier
without that class); ``label`` the most likely sign class and ``class_score`` its probability
given a sign. ``score = det_score * sign_score * class_score``, so a ranking by ``score`` (mAP,
the condenser's weights) puts a confidently found but doubtfully named sign below one that is
both. ``score_threshold`` cuts ``det_score * sign_score`` (whether a sign is there at all: the
classifier may veto a look-alike the detector fell for), so a found sign of an uncertain class
is kept, with its lower product. Without a classifier nothing changes.

Offsets: the GPS subnet's, or fused with the size prior of ``range.json`` that the model folder
may carry (``DetectConfig.offsets``, :mod:`signhunter.detect.ranging`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter import tables
from signhunter.detect import parts as part_files
from signhunter.detect.config import DetectConfig
from signhunter.errors import InputError, WorkStopped
from signhunter.io.problems import SKIPS_FRAME
from signhunter.metadata import detect_metadata
from signhunter.stages import Progress, StageResult

_PART_COLUMNS = [c for c in tables.DETECTIONS.names if c not in ("detection_id", "lat", "lon")]
CLASSIFIER_COLUMNS = ["det_score", "class_score", "sign_score"]  # extra columns, two-stage


@dataclass(frozen=True)
class DetectSummary:
    """What a detect pass did (its table is the :class:`~signhunter.stages.StageResult`'s)."""

    frames: int
    detections: int
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (image path, reason)
    reused_chunks: int = 0
    offsets: str = "network"  # where the offsets came from: network, size, fused or none
    runtime: str = "torch"  # what ran the dense part (signhunter.detect.runtime)
    camera: str = ""  # the camera assumed and where it came from (signhunter.detect.camera)
    cameras: dict = field(default_factory=dict)  # segment -> Camera.to_dict()


class FrameImages:
    """Map-style dataset: item i is ``(i, (3, H, W) float image in [0, 1] or None, error)``."""

    def __init__(self, paths: list[str], sizes: list[tuple[int, int]]):
        self.paths, self.sizes = paths, sizes

    def __len__(self) -> int:
        return len(self.paths)

    def __getitem__(self, i: int):
        import torch

        from signhunter.detect.data import read_rgb

        try:
            img = read_rgb(self.paths[i])
        except InputError as err:
            return i, None, err.message
        h, w = img.shape[:2]
        if (w, h) != self.sizes[i]:
            return (
                i,
                None,
                f"image is {w}x{h} but the frames table says {self.sizes[i][0]}x{self.sizes[i][1]}",
            )
        return i, torch.from_numpy(img).permute(2, 0, 1).float().div_(255.0), None


def sign_here_score(detections: pd.DataFrame) -> pd.Series:
    """What ``score_threshold`` cuts: ``det_score x sign_score`` of a two-stage table (the
    detector's and the classifier's "a sign is here"), ``score`` of a one-stage one."""
    if "det_score" in detections.columns:
        return detections["det_score"] * detections.get("sign_score", 1.0)
    return detections["score"]


def _identity(items):
    return items


def _rows(
    frame_rows: pd.DataFrame,
    outputs,
    classes,
    threshold: float,
    two_stage: bool = False,
    offsets_of: Callable | None = None,
) -> pd.DataFrame:
    """One frame's kept detections as part rows; ``offsets_of(boxes, labels, width, height,
    forward, left, segment=)`` replaces the network's offsets (the range model's and the
    segment's camera, see ranging and camera_offsets)."""
    parts = []
    for (_, row), out in zip(frame_rows.iterrows(), outputs, strict=False):
        scores = out["scores"].detach().cpu().numpy()
        # the threshold cuts "a sign is here" (two-stage: det_score x sign_score, see the
        # module docstring), not the class's certainty
        keep = out.get("keep_scores", out["scores"]).detach().cpu().numpy() >= threshold
        order = np.argsort(-scores[keep], kind="stable")
        boxes = out["boxes"].detach().cpu().numpy()[keep][order]
        labels = out["labels"].detach().cpu().numpy()[keep][order]
        offsets = out["offsets"].detach().cpu().numpy()[keep][order]
        n = len(order)
        names = np.asarray([classes[int(k)] for k in labels], dtype=object)
        if offsets_of is not None and n:
            fwd, left = offsets_of(
                boxes,
                names,
                row["width"],
                row["height"],
                offsets[:, 0],
                offsets[:, 1],
                segment=row["segment"],
            )
            offsets = np.stack([fwd, left], axis=1)
        extra = {}
        if "time" in frame_rows.columns:  # the frame's time, where the input has one
            extra["time"] = np.full(n, row["time"], np.float64)
        if two_stage:
            keys = ("det_scores", "class_scores", "sign_scores")
            for col, key in zip(CLASSIFIER_COLUMNS, keys, strict=True):
                extra[col] = out[key].detach().cpu().numpy()[keep][order].astype(np.float32)
        parts.append(
            pd.DataFrame(
                {
                    "segment": [row["segment"]] * n,
                    "image": [row["image"]] * n,
                    "frame": np.full(n, row["frame"], np.int32),
                    "camera_lat": np.full(n, row["camera_lat"], np.float64),
                    "camera_lon": np.full(n, row["camera_lon"], np.float64),
                    "camera_heading": np.full(n, row["camera_heading"], np.float32),
                    "x1": boxes[:, 0].astype(np.float32),
                    "y1": boxes[:, 1].astype(np.float32),
                    "x2": boxes[:, 2].astype(np.float32),
                    "y2": boxes[:, 3].astype(np.float32),
                    "label": names,
                    "score": scores[keep][order].astype(np.float32),
                    "forward_m": offsets[:, 0].astype(np.float32),
                    "left_m": offsets[:, 1].astype(np.float32),
                }
                | extra
            )
        )
    if not parts:
        cols = _PART_COLUMNS + (CLASSIFIER_COLUMNS if two_stage else [])
        return pd.DataFrame({c: pd.Series(dtype=object) for c in cols})
    return pd.concat(parts, ignore_index=True)


def finish(
    parts: pd.DataFrame, transform: str, two_stage: bool = False, boxes_only: bool = False
) -> pd.DataFrame:
    """Part rows (in frame order) to the detections table: ids and ``lat, lon`` (and, for a
    two-stage model, the extra columns ``det_score, class_score``). ``boxes_only``: offsets and
    positions are null (no camera pose to place a sign with)."""
    from signhunter.geo import CAMERA_POSE, float_columns, offset_to_position

    extras = CLASSIFIER_COLUMNS if two_stage else []
    if len(parts) == 0:
        empty = tables.empty_frame("detections")
        for c in extras:
            empty[c] = pd.Series(dtype=np.float32)
        return empty
    df = parts.reset_index(drop=True).copy()
    lat, lon = offset_to_position(
        *float_columns(df, *CAMERA_POSE, "forward_m", "left_m"), method=transform
    )
    df.insert(0, "detection_id", np.arange(len(df), dtype=np.int64))  # running, in frame order
    df["lat"], df["lon"] = lat, lon
    if boxes_only:
        df[["forward_m", "left_m", "lat", "lon"]] = np.nan  # written as nulls
    # through Arrow: the declared dtypes (object strings, float32 boxes) whatever the parts had
    for c in extras:
        df[c] = df[c].astype(np.float32)
    if "time" in df.columns and df["time"].notna().any():  # frames with a time (video, tables)
        extras = [*extras, "time"]
        df["time"] = df["time"].astype(np.float64)
    return tables.to_pandas(tables.to_arrow(df[tables.DETECTIONS.names + extras], "detections"))


def reader_skips(problems) -> list[tuple[str, str]]:
    """``(path, reason)`` of every frame a reader skipped (counted with the decoding skips)."""
    return [(str(p.path), p.message) for p in problems if p.skips == SKIPS_FRAME]


def detect_survey(
    survey,
    model_dir: str | Path | None = None,
    config: DetectConfig = DetectConfig(),
    work_dir: Path | None = None,
    progress: Progress | None = None,
    on_export: Callable[[Path], None] | None = None,
) -> StageResult[DetectSummary]:
    """The ``detect`` stage over a read survey (:func:`~signhunter.io.segments.read_survey`):
    the model folder ``model_dir`` loaded (None: the shipped default) with the runtime
    ``config.runtime`` names, every frame detected (:func:`detect`), and the images the reader
    skipped counted with those the detector could not decode. ``on_export(path)`` is told when
    a runtime's export is made."""
    from dataclasses import replace

    from signhunter.detect.runtime import load_runtime, resolve_runtime
    from signhunter.detect.weights import load_model, model_fingerprint

    runtime = resolve_runtime(config.runtime, config.device, config.precision)
    config = replace(config, runtime=runtime)
    model, info = load_model(model_dir, device=config.device)
    dense = load_runtime(
        runtime,
        model,
        info.path,
        config.threads,
        config.device,
        on_export=on_export,
        precision=config.precision,
    )
    return detect(
        survey.frames,
        survey.roots,
        model,
        config,
        work_dir=work_dir,
        model_id=model_fingerprint(info.path),  # detector (+ its classifier and size prior)
        progress=progress,
        dense=dense,
        model_path=None if model_dir is None else info.path,
        read_skipped=reader_skips(survey.problems),
    )


def detect(
    frames: pd.DataFrame,
    roots: dict[str, Path],
    model,
    config: DetectConfig = DetectConfig(),
    work_dir: Path | None = None,
    model_id: str = "",
    progress: Progress | None = None,
    dense=None,
    model_path: str | Path | None = None,
    read_skipped=(),
) -> StageResult[DetectSummary]:
    """Detect signs in every frame; see the module docstring for the contract.

    ``progress(frames_done, frames_total, "N detections")`` is called after each chunk.
    ``dense``: what runs the dense part (a runtime of :mod:`signhunter.detect.runtime`, the one
    ``config.runtime`` names); None: the model's own forward. ``model_path`` (None: the shipped
    default) and ``model_id`` (its fingerprint) are recorded in the table's metadata;
    ``read_skipped`` (the images a reader skipped, ``(path, reason)``) join those that fail to
    decode here in the summary's ``skipped``. Raises nothing for an unreadable image.
    """
    import torch
    from torch.utils.data import DataLoader

    from signhunter.detect import camera_offsets
    from signhunter.detect.overlap import overlapped
    from signhunter.detect.runtime import export_id
    from signhunter.detect.sign_detector import as_sign_detector

    export = export_id(dense)  # the exported network a runtime runs, in the run key
    key_id = part_files.run_key_id(model_id, export)
    model = as_sign_detector(model)
    two_stage = model.two_stage
    config, cameras = camera_offsets.detect_setup(frames, roots, model, config)
    offsets_of = camera_offsets.offsets_function(config, model.range_model, cameras)

    # the label strings come from the classifier of a two-stage model (also in the run key)
    classes = model.classes
    frames = frames.reset_index(drop=True)
    n = len(frames)
    chunks = [
        list(range(s, min(s + config.chunk_frames, n))) for s in range(0, n, config.chunk_frames)
    ]
    results: dict[int, tuple[pd.DataFrame, list]] = {}
    paths = [
        str(Path(roots[s]) / im) for s, im in zip(frames["segment"], frames["image"], strict=False)
    ]
    if work_dir is not None:
        work_dir = Path(work_dir)
        part_files.prepare_work_dir(
            work_dir, part_files.run_key(frames, key_id, config, classes, cameras)
        )
        for c in range(len(chunks)):
            part = part_files.load_part(work_dir, c, [paths[i] for i in chunks[c]])
            if part is not None:
                results[c] = part
    reused = len(results)
    done_frames = sum(len(chunks[c]) for c in results)
    total_dets = sum(len(results[c][0]) for c in results)
    if progress is not None and reused:
        progress(done_frames, n, f"{total_dets} detections")

    pending = [c for c in range(len(chunks)) if c not in results]
    batches, batch_chunk = [], []
    for c in pending:
        idx = chunks[c]
        for s in range(0, len(idx), config.batch_size):
            batches.append(idx[s : s + config.batch_size])
            batch_chunk.append(c)
    if batches:
        sizes = list(zip(frames["width"].astype(int), frames["height"].astype(int), strict=False))
        loader = DataLoader(
            FrameImages(paths, sizes),
            batch_sampler=batches,
            num_workers=config.num_workers,
            collate_fn=_identity,
        )
        device = torch.device(config.device)
        model.eval().to(device)
        saved_thresh = model.detector.score_thresh
        # candidates under the final threshold can neither survive nor suppress a kept box,
        # so the detector's own candidate threshold is set to it (faster, same table)
        model.detector.score_thresh = config.score_threshold
        current, cur_parts, cur_skipped = None, [], []

        def decoded():  # (batch, chunk) with the batch's decoded images, on the device
            for batch, c in zip(loader, batch_chunk, strict=False):
                yield (batch, c), [img.to(device) for _, img, _ in batch if img is not None]

        try:
            for (batch, c), outputs in overlapped(model, dense, decoded()):
                if c != current:
                    current, cur_parts, cur_skipped = c, [], []
                good = [i for i, img, _ in batch if img is not None]
                cur_skipped += [(paths[i], err) for i, img, err in batch if img is None]
                if good:
                    cur_parts.append(
                        _rows(
                            frames.iloc[good],
                            outputs,
                            classes,
                            config.score_threshold,
                            two_stage,
                            offsets_of,
                        )
                    )
                if batch[-1][0] == chunks[c][-1]:  # the chunk's last batch
                    part = (
                        pd.concat(cur_parts, ignore_index=True)
                        if cur_parts
                        else _rows(frames.iloc[[]], [], classes, 0.0, two_stage)
                    )
                    results[c] = (part, cur_skipped)
                    if work_dir is not None:
                        part_files.save_part(
                            work_dir, c, part, cur_skipped, [paths[i] for i in chunks[c]]
                        )
                    done_frames += len(chunks[c])
                    total_dets += len(part)
                    if progress is not None:
                        progress(done_frames, n, f"{total_dets} detections")
        except RuntimeError as err:
            if "DataLoader worker" not in str(err):
                raise
            # a decoding worker killed (out of memory, kill -9): the finished parts are kept
            raise WorkStopped(
                f"an image-decoding worker died ({str(err).splitlines()[0]}); "
                f"{done_frames} of {n} frames done"
                + ("; run the same command again to resume" if work_dir is not None else "")
            ) from None
        finally:
            model.detector.score_thresh = saved_thresh
    ordered = [results[c][0] for c in range(len(chunks)) if len(results[c][0])]
    parts = pd.concat(ordered, ignore_index=True) if ordered else pd.DataFrame()
    skipped = [s for c in range(len(chunks)) for s in results[c][1]]
    table = finish(parts, config.transform, two_stage, config.boxes_only)
    summary = DetectSummary(
        frames=n,
        detections=len(table),
        skipped=list(read_skipped) + skipped,
        reused_chunks=reused,
        offsets="none" if config.boxes_only else config.offsets,
        runtime=getattr(dense, "name", "torch"),
        camera="" if config.boxes_only else cameras.describe(),
        cameras=cameras.metadata(),
    )
    meta = detect_metadata(roots, model_path, model_id, config, summary)
    if export:
        meta["runtime_export_sha256"] = export
    return StageResult("detect", table, summary, meta)
