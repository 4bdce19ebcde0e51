"""The inventory fields of each condensed sign: what a road-asset manager keeps per sign.

Beyond the paper. After condensing and the sign filter, every sign gets (docs/condense.md,
"Inventory fields"; the constants are data, :data:`INVENTORY_FILE`, chosen on data/val-val7):

``label``, ``label_score``, ``label_runner_up``, ``label_runner_up_score``
    A vote over the track's detections. Detection i votes for its own label with
    ``w_i = p_i * s_i * h_i / (h_i + h0)``: ``p_i`` the crop classifier's ``class_score``
    (else the detection ``score``), ``s_i`` the "a sign is here" scores (``det_score *
    sign_score``, 1 without them) and the nearness factor of its box height ``h_i`` in pixels
    (a near crop is larger and sharper; ``h0`` = ``label_near_px``). The label with the largest
    sum wins (ties: more votes, then the one seen last); ``label_score`` is its share of the
    whole vote, ``label_runner_up`` the second label (null when there is none) and its share.
``label_confidence``
    The probability that the label is right, from how much evidence the vote had
    (:mod:`signhunter.condense.label_confidence`: the share, the detections, their scores).
``side``
    ``side_model`` ``path`` (shipped): ``left`` when the sign stands left of the road where it
    stands, the direction of travel read from the survey's camera poses nearest the sign
    (:mod:`signhunter.condense.road`), else ``right``. ``offsets``: ``left`` when the mean of
    the detections' ``left_m``, weighted as the weighted average weighs them, is positive (the
    camera frame: left of the heading is positive, docs/geodesy.md); on a curve a far sighting
    sits across the heading. ``path`` was chosen on data/val, data/val2 and data/val3
    (docs/results.md, "The road at the sign").
``facing_deg``
    The azimuth the sign's face points to, clockwise from north. A sign is read from in front,
    so its face points back toward the traffic it serves. ``facing_model`` ``path`` (shipped):
    the road's direction at the sign (:mod:`signhunter.condense.road`) plus 180; ``heading``:
    the score-weighted circular mean of ``camera_heading + 180`` over the detections (the face
    is square to the traffic it serves); ``bearing``: the weighted circular mean of the
    bearings from the sign to each camera (these lean toward the road by the lateral offset,
    most for near views). (:func:`sign_fields` alone, without the poses, uses ``heading``.)
``first_seen``, ``last_seen``
    The earliest and latest ``time`` (seconds) of the track's detections when the tracks table
    has a ``time`` column; null otherwise (``first_frame``/``last_frame`` always exist).
``cov_ee_m2``, ``cov_en_m2``, ``cov_nn_m2``
    The position's 2-D covariance in metres east/north::

        cov = k * (S + sum_i w_i C_i)
        S   = sum_i w_i d_i d_i^T                         spread of the per-detection positions
        C_i = (a r_i)^2 u_i u_i^T + (b r_i)^2 v_i v_i^T + g^2 I     one detection's own error

    with ``w_i`` the weighted average's normalised weights (docs/condense.md), ``d_i`` detection
    i's position minus the sign's, ``u_i``/``v_i`` the unit vectors along/across its ray,
    ``r_i`` its range, ``a`` the range model's relative sigma (``range_rel_sigma``, the fused
    size-prior and network sigma of signhunter/detect/ranging.py), ``b`` the bearing sigma in
    radians, ``g`` the camera GPS sigma, and ``k`` (``ellipse_scale``) calibrated on
    data/val-val7: ``k g^2`` held at the camera's GPS error measured there, ``k`` the scale at
    which the 90 % ellipse (Mahalanobis d^2 <= -2 ln 0.1) holds the true position the share of
    the time (0.91 as shipped) that puts the most of those worlds inside 0.85-0.95.
``post_id``, ``slot``
    Signs on one post (:mod:`signhunter.condense.posts`). They share one position
    (:func:`share_post_positions`), so ``lat``/``lon`` change for them here.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.condense.base import Track
from signhunter.condense.config import CondenseConfig
from signhunter.condense.label_confidence import LabelConfidence
from signhunter.condense.weighted import detection_weights, wrap_lon
from signhunter.errors import ModelError
from signhunter.geo import local_en, local_en_inverse

INVENTORY_FILE = "condense/inventory.json"  # in signhunter/weights (package data)
FACING_MODELS = ("heading", "bearing", "path")
SIDE_MODELS = ("offsets", "path")

# the columns :func:`add_inventory` writes beyond those condense had (label is replaced)
INVENTORY_COLUMNS: dict[str, str] = {
    "label_score": "float32",
    "label_runner_up": "object",
    "label_runner_up_score": "float32",
    "label_confidence": "float32",
    "side": "object",
    "facing_deg": "float32",
    "first_seen": "float64",
    "last_seen": "float64",
    "cov_ee_m2": "float64",
    "cov_en_m2": "float64",
    "cov_nn_m2": "float64",
    "post_id": "int64",
    "slot": "int32",
}


@dataclass(frozen=True)
class InventoryParams:
    """The inventory's constants (module docstring); read from :data:`INVENTORY_FILE`."""

    label_near_px: float = 30.0
    facing_model: str = "path"  # as shipped (INVENTORY_FILE)
    side_model: str = "path"
    range_rel_sigma: float = 0.14
    bearing_sigma_rad: float = 0.02
    gps_sigma_m: float = 2.0
    ellipse_scale: float = 1.0
    post_radius_m: float = 1.5
    post_min_overlap: float = 0.5
    # the most median relative range difference of one post's members (0: not checked)
    post_range_gap: float = 0.0
    # the most share of two groups' member pairs seen apart for the groups to join (1: any)
    post_max_against: float = 1.0
    # the most drift of two members' box-scale log ratio, near against far (0: not checked)
    post_max_drift: float = 0.0
    # the least share of the less-seen member's frames that both were detected in (0: not
    # checked)
    post_min_shared: float = 0.0
    # two signs whose labels are not akin in the catalogue (not one code, not partners, not
    # one family: posts.akin) join only within this radius (0: the post radius) and when
    # stacked or side by side in at least this share of their shared frames (0.5 or less: as
    # any pair)
    post_radius_unakin_m: float = 0.0
    post_min_together_unakin: float = 0.5

    def __post_init__(self) -> None:
        if self.facing_model not in FACING_MODELS:
            raise ValueError(f"facing_model must be one of {FACING_MODELS}")
        if self.side_model not in SIDE_MODELS:
            raise ValueError(f"side_model must be one of {SIDE_MODELS}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name not in ("facing_model", "side_model") and not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{f.name} must be a finite number >= 0, got {v!r}")
        for name in ("post_max_against", "post_min_shared", "post_min_together_unakin"):
            if getattr(self, name) > 1:
                raise ValueError(f"{name} must be a share in [0, 1], got {getattr(self, name)!r}")


def default_inventory_path() -> Path:
    from signhunter.weights import shipped

    return shipped(INVENTORY_FILE)


def load_inventory(path: str | Path | None = None) -> InventoryParams:
    """The parameters in ``path`` (None: the shipped file); ModelError naming the file."""
    from signhunter.modelio import read_header

    path = Path(path) if path is not None else default_inventory_path()
    header = read_header(path, "inventory")
    try:
        return InventoryParams(**header.section("params"))
    except (ValueError, TypeError) as err:
        raise ModelError(f"not an inventory parameter file ({err})", path) from None


# --------------------------------------------------------------------------- one sign


def label_vote(labels, weights) -> tuple[str, float, str | None, float]:
    """``(winner, its share, runner-up or None, its share)`` of a weighted vote.

    ``weights``: each label's vote (already the product of probability and weight). Ties: more
    votes, then the label seen last. All-zero weights count every vote as 1.
    """
    labels = np.asarray(labels, dtype=object)
    w = np.asarray(weights, dtype=np.float64)
    if not (np.isfinite(w).all() and w.sum() > 0):
        w = np.ones(len(labels))
    keys = []
    for label in dict.fromkeys(labels.tolist()):
        mask = labels == label
        keys.append((float(w[mask].sum()), int(mask.sum()), int(np.flatnonzero(mask)[-1]), label))
    keys.sort(reverse=True)
    total = float(w.sum())
    win = keys[0]
    if len(keys) == 1:
        return str(win[3]), win[0] / total, None, 0.0
    return str(win[3]), win[0] / total, str(keys[1][3]), keys[1][0] / total


def vote_weights(group: pd.DataFrame, params: InventoryParams) -> np.ndarray:
    """Each detection's vote ``p * s * h / (h + h0)`` (module docstring), in ``group``'s order."""
    p = group["class_score" if "class_score" in group else "score"].to_numpy(np.float64)
    s = np.ones(len(group))
    for name in ("det_score", "sign_score"):
        if name in group:
            s = s * group[name].to_numpy(np.float64)
    h = np.maximum((group["y2"] - group["y1"]).to_numpy(np.float64), 0.0)
    near = h / (h + params.label_near_px) if params.label_near_px > 0 else np.ones(len(group))
    return p * s * near


def side_of(left_m, weights) -> str:
    """``left`` when the weighted mean lateral offset is positive, else ``right``."""
    w = np.asarray(weights, dtype=np.float64)
    return "left" if float(w @ np.asarray(left_m, dtype=np.float64)) > 0 else "right"


def circular_mean_deg(angles_deg, weights) -> float:
    """Weighted mean direction in [0, 360)."""
    a = np.radians(np.asarray(angles_deg, dtype=np.float64))
    w = np.asarray(weights, dtype=np.float64)
    return float(np.degrees(np.arctan2(w @ np.sin(a), w @ np.cos(a))) % 360.0)


def facing_of(track: Track, sign_lat: float, sign_lon: float, weights, model: str) -> float:
    """The azimuth the sign faces (module docstring), degrees clockwise from north."""
    if model == "heading":
        return circular_mean_deg(track.heading + 180.0, weights)
    east, north = local_en(sign_lat, sign_lon, track.cam_lat, track.cam_lon)
    return circular_mean_deg(np.degrees(np.arctan2(east, north)), weights)


def position_covariance(
    track: Track, sign_lat: float, sign_lon: float, weights, params: InventoryParams
) -> np.ndarray:
    """The 2x2 east/north covariance of the sign's position, m^2 (module docstring)."""
    w = np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    east, north = local_en(sign_lat, sign_lon, track.lat, track.lon)
    d = np.stack([np.asarray(east, np.float64), np.asarray(north, np.float64)], axis=1)
    spread = (d * w[:, None]).T @ d
    b = np.radians(track.bearing_deg)
    u = np.stack([np.sin(b), np.cos(b)], axis=1)  # along the ray (east, north)
    v = np.stack([np.cos(b), -np.sin(b)], axis=1)  # across it
    r = track.range_m
    along = (params.range_rel_sigma * r) ** 2 * w
    across = (params.bearing_sigma_rad * r) ** 2 * w
    model = (u * along[:, None]).T @ u + (v * across[:, None]).T @ v
    model = model + params.gps_sigma_m**2 * np.eye(2)
    return params.ellipse_scale * (spread + model)


def sign_fields(
    group: pd.DataFrame,
    segment: str,
    sign_lat: float,
    sign_lon: float,
    params: InventoryParams,
    config: CondenseConfig,
) -> dict:
    """Every per-sign inventory field of one track (its rows of the tracks table) but the
    post's, and its ``label``. ``side`` and ``facing_deg`` by the track's own detections
    (``offsets``; ``heading`` or ``bearing``, ``heading`` for ``path``): the ``path`` models
    need the segment's camera poses (:func:`add_inventory`)."""
    group = group.sort_values(["frame", "detection_id"], kind="stable")
    track = Track.from_frame(0, segment, group)
    label, share, runner, runner_share = label_vote(track.label, vote_weights(group, params))
    w = detection_weights(track, config.weight_d0_m)
    cov = position_covariance(track, sign_lat, sign_lon, w, params)
    model = "heading" if params.facing_model == "path" else params.facing_model
    times = group["time"].to_numpy(np.float64) if "time" in group else np.array([np.nan])
    times = times[np.isfinite(times)]
    return {
        "label": label,
        "label_score": share,
        "label_runner_up": runner,
        "label_runner_up_score": runner_share,
        "side": side_of(track.left, w),
        "facing_deg": facing_of(track, sign_lat, sign_lon, track.score, model),
        "first_seen": float(times.min()) if len(times) else np.nan,
        "last_seen": float(times.max()) if len(times) else np.nan,
        "cov_ee_m2": float(cov[0, 0]),
        "cov_en_m2": float(cov[0, 1]),
        "cov_nn_m2": float(cov[1, 1]),
    }


# --------------------------------------------------------------------------- the table


def add_inventory(
    tracks: pd.DataFrame,
    signs: pd.DataFrame,
    params: InventoryParams | None = None,
    config: CondenseConfig | None = None,
    label_model: LabelConfidence | None = None,
) -> pd.DataFrame:
    """``signs`` with the inventory columns (:data:`INVENTORY_COLUMNS`) and the voted ``label``.

    ``tracks``: the stitched tracks (``track_id`` = ``sign_id``) with the ``tracks`` columns
    (and ``class_score``, ``det_score``, ``sign_score``, ``time`` where they exist); ``signs``:
    the signs to describe, after any filter (posts group only the signs kept);
    ``label_model``: the ``label_confidence`` model (None: the shipped one).
    """
    from signhunter.condense.label_confidence import label_cues, load_label_confidence
    from signhunter.condense.posts import group_posts

    params = params or load_inventory()
    label_model = label_model or load_label_confidence()
    config = config or CondenseConfig()
    out = signs.copy()
    if out.empty:
        for name, dtype in INVENTORY_COLUMNS.items():
            out[name] = pd.Series(dtype=dtype)
        return out
    groups = {int(k): g for k, g in tracks.groupby("track_id", sort=False)}
    rows = [
        sign_fields(
            groups[int(s.sign_id)], str(s.segment), float(s.lat), float(s.lon), params, config
        )
        for s in out.itertuples(index=False)
    ]
    extra = pd.DataFrame(rows, index=out.index)
    out["label"] = extra.pop("label").astype(object)
    for name in extra.columns:
        out[name] = extra[name]
    out["label_confidence"] = label_model.predict(label_cues(out))
    post_id, slot = group_posts(tracks, out, params)
    out["post_id"], out["slot"] = post_id, slot
    share_post_positions(out, params)
    if "path" in (params.side_model, params.facing_model):
        heading, left = road_directions(tracks, out)
        known = np.isfinite(heading) & np.isfinite(left)  # else the track's own reading stays
        if params.side_model == "path":
            side = np.where(left > 0, "left", "right").astype(object)
            out["side"] = np.where(known, side, out["side"].to_numpy(object))
        if params.facing_model == "path":
            facing = (heading + 180.0) % 360.0
            out["facing_deg"] = np.where(known, facing, out["facing_deg"].to_numpy(np.float64))
    # every declared dtype, object too, nulls as None: pandas infers a string dtype (nulls
    # NaN) for a column of labels and object (nulls None) for one of nulls only, so a table's
    # dtypes, and two tables' equality, would hang on their content
    for name, dtype in INVENTORY_COLUMNS.items():
        if dtype == "object":
            col = out[name].astype(object)
            out[name] = col.where(col.notna(), None)
    return out.astype({k: v for k, v in INVENTORY_COLUMNS.items() if v != "object"})


def road_directions(tracks: pd.DataFrame, signs: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """``(heading_deg, left_m)`` of the road at each sign of ``signs`` (in order; at its
    ``lat``/``lon``, a post's shared position), from the camera poses of its segment in
    ``tracks`` that drive its way (turned less than ``road.MAX_TURN_DEG`` from the mean heading
    of its own track's frames; :mod:`signhunter.condense.road`); NaN where there is no pose."""
    from signhunter.condense.road import road_at, segment_poses

    poses = segment_poses(tracks)
    rad = np.radians(tracks["camera_heading"].to_numpy(np.float64))
    unit = pd.DataFrame({"s": np.sin(rad), "c": np.cos(rad), "track_id": tracks["track_id"]})
    mean = unit.groupby("track_id").mean()  # NaN headings drop out of the sums
    along_of = np.degrees(np.arctan2(mean["s"], mean["c"])) % 360.0
    along = along_of.reindex(signs["sign_id"].to_numpy()).to_numpy(np.float64)
    heading = np.full(len(signs), np.nan)
    left = np.full(len(signs), np.nan)
    segment = signs["segment"].astype(str).to_numpy()
    lat, lon = signs["lat"].to_numpy(np.float64), signs["lon"].to_numpy(np.float64)
    for name in np.unique(segment):
        if name not in poses:
            continue  # no camera pose of that segment: NaN
        at = np.flatnonzero(segment == name)
        heading[at], left[at] = road_at(poses[name], lat[at], lon[at], along[at])
    return heading, left


def share_post_positions(signs: pd.DataFrame, params: InventoryParams) -> None:
    """Give the members of each post one position, in place (module docstring, ``post_id``).

    The post's position is the information-weighted mean of its members' own positions, each
    weighted by the inverse of its covariance less the camera GPS share (``ellipse_scale *
    gps_sigma_m**2`` on both axes: the members were seen from the same frames, so that share is
    common to them and says nothing about which member is better placed). Each member keeps
    its own covariance, grown by its displacement d (``ellipse_scale * d d^T``): the members'
    errors are correlated, so the information of the mean would claim too much.
    """
    if signs.empty:
        return
    gps = params.ellipse_scale * params.gps_sigma_m**2 * np.eye(2)
    for idx in signs.groupby("post_id", sort=False).indices.values():
        if len(idx) < 2:
            continue
        rows = signs.iloc[idx]
        lat0, lon0 = float(rows["lat"].iloc[0]), float(rows["lon"].iloc[0])
        east, north = local_en(lat0, lon0, rows["lat"].to_numpy(), rows["lon"].to_numpy())
        x = np.stack([np.asarray(east, np.float64), np.asarray(north, np.float64)], axis=1)
        cov = np.stack(
            [
                rows[c].to_numpy(np.float64)
                for c in ("cov_ee_m2", "cov_en_m2", "cov_en_m2", "cov_nn_m2")
            ],
            axis=1,
        ).reshape(-1, 2, 2)
        if not np.isfinite(cov).all():
            continue  # a member without a usable covariance: the post keeps its own positions
        info = np.linalg.inv(cov - gps + 1e-6 * np.eye(2))
        centre = np.linalg.solve(info.sum(axis=0), np.einsum("kij,kj->i", info, x))
        lat, lon = local_en_inverse(lat0, lon0, float(centre[0]), float(centre[1]))
        d = centre[None, :] - x
        grown = cov + params.ellipse_scale * d[:, :, None] * d[:, None, :]
        at = signs.index[idx]
        signs.loc[at, "lat"], signs.loc[at, "lon"] = float(lat), wrap_lon(float(lon))
        signs.loc[at, "cov_ee_m2"] = grown[:, 0, 0]
        signs.loc[at, "cov_en_m2"] = grown[:, 0, 1]
        signs.loc[at, "cov_nn_m2"] = grown[:, 1, 1]
