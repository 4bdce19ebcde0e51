from __future__ import annotations

import math

import pytest
import torch

from signhunter.detect.loss import classification_loss, focal_loss, focal_loss_e


def _logit(p: float) -> float:
    return math.log(p / (1 - p))


@pytest.mark.parametrize("p_t", [0.05, 0.3, 0.5, 0.7, 0.95])
def test_fle_is_the_papers_formula_for_positives_and_negatives(p_t):
    expected = -((1 - p_t) ** math.exp(1 - p_t)) * math.log(p_t)
    pos = focal_loss_e(torch.tensor([_logit(p_t)]), torch.tensor([1.0]), alpha=-1)
    # a negative target with predicted p = 1 - p_t has the same p_t
    neg = focal_loss_e(torch.tensor([_logit(1 - p_t)]), torch.tensor([0.0]), alpha=-1)
    assert float(pos) == pytest.approx(expected, rel=1e-5)
    assert float(neg) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("p_t", [0.05, 0.3, 0.5, 0.9])
def test_fl_gamma_2_is_lins_formula(p_t):
    expected = -((1 - p_t) ** 2) * math.log(p_t)
    got = focal_loss(torch.tensor([_logit(p_t)]), torch.tensor([1.0]), gamma=2.0, alpha=-1)
    assert float(got) == pytest.approx(expected, rel=1e-5)


@pytest.mark.slow
def test_fl_matches_torchvision_with_alpha():
    from torchvision.ops import sigmoid_focal_loss

    logits = torch.linspace(-4, 4, 17)
    targets = (torch.arange(17) % 3 == 0).float()
    ours = focal_loss(logits, targets, gamma=2.0, alpha=0.25)
    theirs = sigmoid_focal_loss(logits, targets, alpha=0.25, gamma=2.0, reduction="none")
    assert torch.allclose(ours, theirs, atol=1e-6)


def test_fle_crosses_fl_near_p_t_0_3_as_the_paper_says():
    # Appendix: FLe is above FL(gamma=2) for p_t > ~0.3 and below it under that
    def both(p):
        x, t = torch.tensor([_logit(p)]), torch.tensor([1.0])
        return float(focal_loss_e(x, t, alpha=-1)), float(focal_loss(x, t, alpha=-1))

    fle, fl = both(0.2)
    assert fle < fl
    fle, fl = both(0.5)
    assert fle > fl


def test_unknown_loss_name_lists_the_choices():
    from signhunter.errors import ConfigError

    with pytest.raises(ConfigError, match="expected one of fl, fle"):
        classification_loss("ce")
