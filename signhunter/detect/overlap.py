"""The dense part of one batch run beside the rest of the previous one, so the cores never wait.

A frame's time in ``detect`` is the dense part (backbone, FPN, heads: 97-98 % of it with the
shipped model, docs/benchmarks.md) and what surrounds it: decoding the JPEG, decoding the head
outputs (anchors, NMS), the crop classifier, the offsets and the table's rows. Run one after
the other, the cores idle in the serial stretches of the latter. :func:`overlapped` runs the
dense part of batch ``k`` (:func:`~signhunter.detect.runtime.dense_batch`) in one worker
thread while the caller's thread finishes batch ``k - 1``
(:func:`~signhunter.detect.runtime.finish_batch`), hands it on, and pulls batch ``k + 1``
from its source (the DataLoader, whose worker processes decode ahead). torch, ONNX Runtime
and OpenVINO release the GIL while they compute.

The detections are the serial ones, bit for bit: each batch goes through the same functions
with the same inputs, and the worker thread runs torch with the caller's thread count (a new
thread would otherwise get torch's default). At most two batches are in flight.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any


def overlapped(
    model, dense, batches: Iterable[tuple[Any, list]]
) -> Iterator[tuple[Any, list[dict]]]:
    """``(item, outputs)`` for each ``(item, images)`` of ``batches``, in their order, where
    ``outputs`` is :func:`~signhunter.detect.runtime.run_model` of the images (``[]`` for none).
    ``item`` is the caller's, passed through untouched; ``dense`` None runs the model's own
    modules (:class:`~signhunter.detect.runtime.TorchDense`: its forward, bit for bit). An error
    in either half is raised here, at its batch; the worker is shut down however the loop ends."""
    import torch

    from signhunter.detect.runtime import TorchDense, dense_batch, detector_of, finish_batch

    if dense is None:
        dense = TorchDense(detector_of(model))
    threads = torch.get_num_threads()

    def start() -> None:  # the worker thread: torch's thread count as the caller's
        torch.set_num_threads(threads)

    def front(images):
        with torch.inference_mode():
            return dense_batch(model, dense, images)

    def back(images, future) -> list[dict]:
        if future is None:
            return []
        with torch.inference_mode():
            return finish_batch(model, dense, images, future.result())

    pending = None
    with ThreadPoolExecutor(max_workers=1, initializer=start) as pool:
        try:
            for item, images in batches:
                future = pool.submit(front, images) if images else None
                if pending is not None:
                    yield pending[0], back(pending[1], pending[2])
                pending = (item, images, future)
            if pending is not None:
                yield pending[0], back(pending[1], pending[2])
        finally:
            if pending is not None and pending[2] is not None:
                pending[2].cancel()


def serial(model, dense, batches: Iterable[tuple[Any, list]]) -> Iterator[tuple[Any, list[dict]]]:
    """What :func:`overlapped` yields, each batch run whole before the next is pulled: the
    reference its tests and ``benchmarks/detect_overlap.py`` compare it with."""
    import torch

    from signhunter.detect.runtime import run_model

    for item, images in batches:
        with torch.inference_mode():
            yield item, run_model(model, dense, images) if images else []
