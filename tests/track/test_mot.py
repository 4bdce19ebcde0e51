from __future__ import annotations

import numpy as np
import pytest
from track_scene import make_scene

from signhunter.track.mot import hota, tracking_metrics, truth_sign_ids


def perfect_tracks(ann):
    t = ann.copy()
    codes = {s: i for i, s in enumerate(sorted(set(ann["sign_id"])))}
    t["track_id"] = [codes[s] for s in ann["sign_id"]]
    return t


def test_perfect_tracks_score_one():
    ann, _ = make_scene(frames=8, n_signs=5, seed=1)
    m = tracking_metrics(perfect_tracks(ann), ann)
    assert m["idf1"] == pytest.approx(1.0) and m["mota"] == pytest.approx(1.0)
    assert m["hota"] == pytest.approx(1.0) and m["num_switches"] == 0
    assert (truth_sign_ids(perfect_tracks(ann), ann) == ann["sign_id"].to_numpy()).all()


def test_one_split_track_costs_idf1():
    ann, _ = make_scene(frames=8, n_signs=5, seed=1)
    t = perfect_tracks(ann)
    sign = t["sign_id"].value_counts().index[0]  # the longest truth track
    n = int((t["sign_id"] == sign).sum())
    rows = t.index[t["sign_id"] == sign]
    late = rows[n // 2 :]
    t.loc[late, "track_id"] = 999
    m = tracking_metrics(t, ann)
    # IDF1 = 2 IDTP / (|gt| + |pred|): the split half of the track is an identity miss
    total = len(ann)
    assert m["idf1"] == pytest.approx((total - len(late)) / total)
    assert m["num_switches"] == 1 and m["hota"] < 1.0


def test_hota_on_a_hand_case():
    # one truth object over 2 frames, matched by tracker ids 1 then 2 (IoU 1):
    # DetA = 1; AssA = mean over TPs of 1 / (2 + 1 - 1) = 0.5; HOTA = sqrt(0.5)
    frames = [
        (np.array([0]), np.array([1]), np.array([[1.0]])),
        (np.array([0]), np.array([2]), np.array([[1.0]])),
    ]
    h = hota(frames)
    assert h["deta"] == pytest.approx(1.0) and h["assa"] == pytest.approx(0.5)
    assert h["hota"] == pytest.approx(np.sqrt(0.5))


def test_hota_over_the_alphas_pinned_to_trackeval():
    """Two objects over four frames, an identity switch and one half-overlapping match; the
    expected values worked by hand, and TrackEval 1.3.0's HOTA gives the same three figures
    (0.756531, 0.864662, 0.661988: ``HOTA().eval_sequence`` on these frames).

    frames: (g0 t0, g1 t1) twice at similarity 1; g0 t2 at 1; g1 t1 at 0.5. Counts: g0 3,
    g1 3; t0 2, t1 3, t2 1. At the ten alphas <= 0.5 all six pairs match: DetA 1, AssA =
    (2 * 2/3 + 3 * 3/3 + 1 * 1/3) / 6 = 7/9. At the nine alphas > 0.5 the half match is a miss
    and a false positive: DetA 5/7, AssA = (2 * 2/3 + 2 * 2/4 + 1 * 1/3) / 5 = 8/15.
    """
    eye = np.eye(2)
    frames = [
        (np.array([0, 1]), np.array([0, 1]), eye),
        (np.array([0, 1]), np.array([0, 1]), eye),
        (np.array([0]), np.array([2]), np.array([[1.0]])),
        (np.array([1]), np.array([1]), np.array([[0.5]])),
    ]
    h = hota(frames)
    assert h["deta"] == pytest.approx((10 * 1 + 9 * 5 / 7) / 19)
    assert h["assa"] == pytest.approx((10 * 7 / 9 + 9 * 8 / 15) / 19)
    assert h["hota"] == pytest.approx((10 * np.sqrt(7 / 9) + 9 * np.sqrt(5 / 7 * 8 / 15)) / 19)
    assert (h["hota"], h["deta"], h["assa"]) == pytest.approx(
        (0.756531, 0.864662, 0.661988), abs=1e-6
    )
