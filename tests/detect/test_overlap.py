"""The dense part beside the previous batch's rest: the serial detections, bit for bit."""

from __future__ import annotations

import pytest


def _batches():
    import torch

    g = torch.Generator().manual_seed(3)
    sizes = [[(120, 160), (100, 150)], [], [(96, 128)], [(130, 90), (64, 64)]]
    return [(k, [torch.rand(3, h, w, generator=g) for h, w in b]) for k, b in enumerate(sizes)]


def test_overlapped_gives_run_models_outputs_in_order(tiny_model):
    import torch

    from signhunter.detect.overlap import overlapped
    from signhunter.detect.runtime import TorchDense, run_model

    tiny_model.score_thresh = 0.0
    dense = TorchDense(tiny_model)
    batches = _batches()
    with torch.inference_mode():
        serial = [run_model(tiny_model, dense, imgs) if imgs else [] for _, imgs in batches]
    got = list(overlapped(tiny_model, dense, iter(batches)))
    assert [item for item, _ in got] == [0, 1, 2, 3]  # the caller's items, in order
    assert [len(out) for _, out in got] == [2, 0, 1, 2]  # a batch without images gives []
    for (_, outs), ref in zip(got, serial, strict=True):
        for a, b in zip(outs, ref, strict=True):
            assert a.keys() == b.keys()
            assert all(torch.equal(a[k], b[k]) for k in a)


class _Recording:
    """A dense part that notes the thread and torch's thread count it ran with, and fails on
    the batch of a given size."""

    name = "recording"

    def __init__(self, model, fail_width: int | None = None):
        from signhunter.detect.runtime import TorchDense

        self.inner, self.fail_width, self.seen = TorchDense(model), fail_width, []

    def run(self, batch):
        import threading

        import torch

        self.seen.append((threading.get_ident(), torch.get_num_threads()))
        if batch.shape[-1] == self.fail_width:
            raise RuntimeError("the dense part failed")
        return self.inner.run(batch)


def test_the_dense_part_runs_in_one_other_thread_with_the_callers_thread_count(tiny_model):
    import threading

    import torch

    from signhunter.detect.overlap import overlapped

    dense = _Recording(tiny_model)
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        list(overlapped(tiny_model, dense, iter(_batches())))
    finally:
        torch.set_num_threads(before)
    threads = {t for t, _ in dense.seen}
    assert len(dense.seen) == 3  # the three batches with images
    assert len(threads) == 1 and threading.get_ident() not in threads
    assert {n for _, n in dense.seen} == {1}


def test_an_error_in_the_dense_part_is_raised_at_its_batch(tiny_model):
    from signhunter.detect.overlap import overlapped

    # the third batch (96x128) is padded to 128 wide; the first (up to 160) to 160
    dense = _Recording(tiny_model, fail_width=128)
    done = []
    with pytest.raises(RuntimeError, match="the dense part failed"):
        for item, _ in overlapped(tiny_model, dense, iter(_batches())):
            done.append(item)
    assert done == [0, 1]  # the batches before it were handed on
