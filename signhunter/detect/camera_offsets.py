"""Camera-frame offsets of boxes seen by a camera other than the one the models were trained on.

The size prior's ``K = h Z = f H`` (:mod:`signhunter.detect.ranging`) was fitted on frames of
the focal length it records (``RangeModel.reference_focal_px``: the camera's where known, as in
the shipped ``range.json``, else the fitted ``focal_px``): under a camera of vertical focal
length ``fy`` the same sign at the same range is ``fy / f_prior`` times as tall, so
``K_new = K * fy / f_prior`` (done here by measuring the box height in the prior's own pixels:
``h' = (y_bottom - y_top) * f_prior`` in undistorted normalised coordinates, and
``Z = K / h'``). The GPS subnet learned its range from apparent size on the trained camera
(:data:`~signhunter.detect.camera.TRAINED_FOCAL_PX`): its range is converted the same way,
``Z_net' = Z_net * fy / TRAINED_FOCAL_PX`` (a box of the same pixel height is that much nearer
or farther). The lateral offset of every source follows the range
along the bearing ray of the box centre under the camera: ``left = -x Z`` with ``x = (u - cx) /
fx`` after undistortion (:meth:`~signhunter.detect.camera.Camera.normalized`).

:func:`detect_setup` settles a pass's offset source and cameras, :func:`offsets_function` the
per-frame function the stage's rows call, for the local engine and the ray engine alike.

For the trained camera (:meth:`~signhunter.detect.camera.Camera.is_trained`) nothing changes:
:func:`camera_offsets` is :func:`signhunter.detect.ranging.apply_offsets`, byte for byte.
Measured on worlds rendered at 50, 65 and 90 degrees: docs/results.md "Other cameras".
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from signhunter.detect import ranging
from signhunter.detect.camera import TRAINED_FOCAL_PX, Camera


def box_geometry(
    camera: Camera, boxes, focal_px: float = TRAINED_FOCAL_PX
) -> tuple[np.ndarray, np.ndarray]:
    """``(x, h')`` of boxes ``(N, 4)`` (pixel edges): the undistorted normalised column of each
    box centre and its height in the pixels of a camera of focal length ``focal_px`` (top and
    bottom edge undistorted at the centre column)."""
    boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
    u = 0.5 * (boxes[:, 0] + boxes[:, 2])
    v = np.concatenate([0.5 * (boxes[:, 1] + boxes[:, 3]), boxes[:, 1], boxes[:, 3]])
    x, y = camera.normalized(np.tile(u, 3), v)
    n = len(boxes)
    return x[:n], (y[2 * n :] - y[n : 2 * n]) * focal_px


def camera_offsets(
    source: str,
    model,
    camera: Camera,
    boxes,
    labels,
    width,
    height,
    forward_m,
    left_m,
    rel_sigma_network: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(forward_m, left_m)`` of one frame's boxes under ``camera`` for a resolved offset
    ``source`` (network, size or fused; ``model`` the :class:`~signhunter.detect.ranging.
    RangeModel`, None for network). ``forward_m, left_m``: the GPS subnet's outputs.
    ``rel_sigma_network`` overrides the fusion's network error (None: the model's)."""
    if camera.is_trained():
        return ranging.apply_offsets(source, model, boxes, labels, width, height, forward_m, left_m)
    boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
    fwd_net = np.asarray(forward_m, np.float64) * (camera.fy / TRAINED_FOCAL_PX)
    if source == "network":
        x, _ = box_geometry(camera, boxes)
        return fwd_net, -x * fwd_net
    x, h_prior = box_geometry(camera, boxes, model.reference_focal_px)  # the prior's pixels
    h = np.maximum(h_prior, 1.0) * np.exp(-model.config.height_bias)
    fwd_size = model.k_of(labels) / h
    if source == "size":
        return fwd_size, -x * fwd_size
    cut = (boxes[:, 1] <= ranging.EDGE_PX) | (
        boxes[:, 3] >= np.asarray(height, np.float64) - ranging.EDGE_PX
    )
    fused = ranging.fused_range(model, labels, fwd_size, fwd_net, rel_sigma_network)
    fwd = np.where(cut, np.maximum(fwd_net, 0.5), fused)
    return fwd, -x * fwd


def detect_setup(frames, roots: dict, model, config):
    """``(config with the offsets' source resolved, CameraSet)``: what
    :func:`~signhunter.detect.stage.detect` (and the ray engine's driver) settles before its
    first frame: the run key names the source actually used, and each segment's camera
    (:mod:`signhunter.detect.camera`)."""
    from signhunter.detect.camera import CameraSet, resolve_cameras
    from signhunter.detect.sign_detector import as_sign_detector

    config = config.validate()
    model = as_sign_detector(model)
    source = ranging.resolve_source(config.offsets, model.range_model)
    config = replace(config, offsets=source)
    cameras = (
        CameraSet({})
        if config.boxes_only
        else resolve_cameras(frames, roots, config.camera_file, config.hfov_deg)
    )
    return config, cameras


def offsets_function(config, range_model, cameras):
    """The ``offsets_of`` of :func:`signhunter.detect.stage._rows` (None: the network's, under
    the trained camera)."""
    source = config.offsets
    if source == "network" and cameras.all_trained():
        return None

    def offsets_of(boxes, labels, width, height, forward, left, segment=None):
        camera = cameras.for_frame(segment, width, height)
        return camera_offsets(
            source, range_model, camera, boxes, labels, width, height, forward, left
        )

    return offsets_of
