"""benchmarks.change_evidence: the changes of each year pair scored and pooled."""

from __future__ import annotations

from changes_tables import NEW, OLD, signs, truth_world

from benchmarks.change_evidence import TYPES, pooled_scores
from signhunter.changes.config import ChangesConfig


def test_the_scores_of_the_year_pairs_are_summed_per_type():
    # the hand-made pair of surveys is a perfect prediction: one right claim of each type, one
    # true change found; two such pairs pool to two of each
    tables = {"old": signs(OLD), "new": signs(NEW)}
    run = ("world", (2012, 2013), tables, (truth_world(), None, None))
    pooled, unconfirmed = pooled_scores([run, run], ChangesConfig())
    assert set(pooled) == set(TYPES)
    for t in TYPES:
        assert pooled[t] == [2, 2, 2, 2], t  # right, predicted, found, truth
    assert unconfirmed == 0
