"""benchmarks.post_cues: the pairs of truth signs and the drift table, worked by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks.post_cues import drift_table, post_pairs, shared_table

M_PER_DEG = 6_371_000 * np.pi / 180  # one degree of latitude on the paper's sphere


def _boxes(sign: str, sides, x: float, top: float, segment="s0") -> pd.DataFrame:
    sides = np.asarray(sides, np.float64)
    return pd.DataFrame(
        {
            "segment": segment,
            "sign_id": sign,
            "frame": np.arange(len(sides)),
            "x1": x - sides / 2,
            "y1": top,
            "x2": x + sides / 2,
            "y2": top + sides,
        }
    )


def test_pairs_of_boxed_signs_are_linked_and_drift_as_their_posts_say():
    # a and b on post 0 (b a plate half a's size under it: ratio 2 in every frame, drift 0);
    # c on post 1, 10 m north, stacked over a at 50 then 30 m while a is at 40 then 20 m (sides
    # 800 / range): a / c is 1.25 from afar and 1.5 near, a drift of log 1.2; b / c the same.
    # d, 20 m north, lies beyond the 15 m radius of everything but c (10 m), and never shares a
    # frame with it: no pair. e is in another segment.
    ann = pd.concat(
        [
            _boxes("a", [20, 40], 500, 300),
            _boxes("b", [10, 20], 500, 400),
            _boxes("c", [16, 800 / 30], 500, 100),
            _boxes("d", [30], 900, 300).assign(frame=5),
            _boxes("e", [20, 40], 500, 300, segment="s1"),
        ],
        ignore_index=True,
    )
    north = {"a": 0.0, "b": 0.0, "c": 10.0, "d": 20.0, "e": 0.0}
    post = {"a": 0, "b": 0, "c": 1, "d": 2, "e": 0}
    signs = pd.DataFrame(
        {
            "sign_id": list(north),
            "lat": [n / M_PER_DEG for n in north.values()],
            "lon": 0.0,
            "post_id": list(post.values()),
        }
    )
    pairs = post_pairs(ann, signs, radius_m=15.0, min_overlap=0.7)
    assert pairs[["sign_a", "sign_b"]].values.tolist() == [["a", "b"], ["a", "c"], ["b", "c"]]
    assert pairs["distance_m"].tolist() == pytest.approx([0.0, 10.0, 10.0])
    assert pairs["same_post"].tolist() == [True, False, False]
    assert pairs["linked"].tolist() == [True, True, True]
    assert pairs["drift"].tolist() == pytest.approx([0.0, np.log(1.2), np.log(1.2)], abs=1e-12)
    # log 1.2 = 0.182: a limit of 0.1 or 0.15 keeps both links across the posts apart, 0.2 none;
    # no limit splits a and b
    table = drift_table(pairs, drifts=(0.1, 0.15, 0.2))
    assert table["kept_apart"].tolist() == [2, 2, 0]
    assert table["split"].tolist() == [0, 0, 0]


def test_the_drift_is_measured_over_the_stacked_frames_and_unstacked_pairs_are_not_linked():
    # g over h on one post in frames 0 and 1 (ratio 2 both times: drift 0); in frame 2 h's box
    # is 400 px to the right and 40 px high (ratio 60 / 40 = 1.5), not stacked. Two of three
    # frames stacked: linked. Over all three frames the drift would be log(2 / 1.5) (nearest
    # frame 2, farthest frame 0); over the stacked ones it is 0, as on_one_post measures it.
    # i and j, 5 m apart in another segment, stand 800 px apart in both shared frames.
    ann = pd.concat(
        [
            _boxes("g", [20, 40, 60], 500, 300, segment="s2"),
            _boxes("h", [10, 20], 500, 400, segment="s2"),
            _boxes("h", [40], 900, 400, segment="s2").assign(frame=2),
            _boxes("i", [20, 20], 100, 300, segment="s3"),
            _boxes("j", [20, 20], 900, 300, segment="s3"),
        ],
        ignore_index=True,
    )
    signs = pd.DataFrame(
        {
            "sign_id": ["g", "h", "i", "j"],
            "lat": [0.0, 0.0, 0.0, 5 / M_PER_DEG],
            "lon": 0.0,
            "post_id": [0, 0, 1, 2],
        }
    )
    pairs = post_pairs(ann, signs, radius_m=15.0, min_overlap=0.7)
    assert pairs[["sign_a", "sign_b"]].values.tolist() == [["g", "h"], ["i", "j"]]
    assert pairs["same_post"].tolist() == [True, False]
    assert pairs["linked"].tolist() == [True, False]
    assert pairs["drift"].iloc[0] == pytest.approx(0.0, abs=1e-12)
    # the unlinked pair counts in neither column of the table
    table = drift_table(pairs, drifts=(0.0, 0.1))
    assert table["kept_apart"].tolist() == [0, 0]
    assert table["split"].tolist() == [0, 0]


def test_signs_of_two_surveys_are_not_paired_though_their_frames_share_numbers():
    # k (first survey) over l (second survey) in frames 0 and 1 of one segment: one place, but
    # never in one picture; m over k in the first survey is a pair
    ann = pd.concat(
        [
            _boxes("k", [20, 40], 500, 300).assign(year=1),
            _boxes("l", [10, 20], 500, 400).assign(year=2),
            _boxes("m", [10, 20], 500, 200).assign(year=1),
        ],
        ignore_index=True,
    )
    signs = pd.DataFrame({"sign_id": ["k", "l", "m"], "lat": 0.0, "lon": 0.0, "post_id": [0, 1, 0]})
    pairs = post_pairs(ann, signs, radius_m=15.0, min_overlap=0.7)
    assert pairs[["sign_a", "sign_b"]].values.tolist() == [["k", "m"]]


def test_the_shared_share_counts_the_frames_of_the_less_seen_sign():
    # p in frames 0-3, q (another post, 6 m on, stacked under p where both are boxed) in 2-5:
    # 2 shared of 4, a share of 0.5; a least share of 0.6 refuses the link, 0.5 does not
    ann = pd.concat(
        [
            _boxes("p", [20, 22, 24, 26], 500, 300),
            _boxes("q", [10, 11, 12, 13], 500, 400).assign(frame=lambda f: f["frame"] + 2),
        ],
        ignore_index=True,
    )
    signs = pd.DataFrame(
        {"sign_id": ["p", "q"], "lat": [0.0, 6 / M_PER_DEG], "lon": 0.0, "post_id": [0, 1]}
    )
    pairs = post_pairs(ann, signs, radius_m=15.0, min_overlap=0.7)
    assert pairs["linked"].tolist() == [True]
    assert pairs["shared_share"].tolist() == [2 / 4]
    table = shared_table(pairs, shares=(0.5, 0.6))
    assert table["kept_apart"].tolist() == [0, 1]
    assert table["split"].tolist() == [0, 0]
