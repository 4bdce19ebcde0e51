"""How well a trained crop classifier does: top-1 on the training and held-out crops, per class,
the held-out signs it still calls a sign and the mined false positives it calls background.
``data``: the training run's prepared crops (:mod:`signhunter.detect.train_classifier`)."""

from __future__ import annotations

import numpy as np

from signhunter.detect.classifier_augment import centre_crops


def predict_classes(model, crops, batch: int = 512, sign: bool = False):
    """Predicted class indices (never the background) of ``crops``; ``sign``: also each
    crop's probability of being a sign."""
    from signhunter.detect.classifier import classify

    out = [classify(model, crops[i : i + batch]) for i in range(0, len(crops), batch)]
    idx = np.concatenate([o[0] for o in out]) if out else np.zeros(0, np.int64)
    if not sign:
        return idx
    return idx, (np.concatenate([o[2] for o in out]) if out else np.zeros(0, np.float32))


def per_class_accuracy(names: list[str], truth: np.ndarray, pred: np.ndarray) -> dict:
    """label -> {"n", "correct", "accuracy", "known"}; ``known`` False: a class the classifier
    does not have (never trained on), which it can never get right."""
    result: dict = {}
    for name, t, p in zip(names, truth, pred, strict=True):
        r = result.setdefault(name, {"n": 0, "correct": 0, "known": bool(t >= 0)})
        r["n"] += 1
        r["correct"] += int(t >= 0 and t == p)
    for r in result.values():
        r["accuracy"] = r["correct"] / r["n"]
    return dict(sorted(result.items()))


def score_classifier(model, data) -> dict:
    """Top-1 on the training and held-out crops, sign retention and background rejection."""
    import torch

    cfg, train_set, n_real = data.cfg, data.train_set, data.n_real
    # train accuracy on the real crops (the rendered ones follow them in the set)
    train_pred = np.concatenate(
        [
            predict_classes(model, centre_crops(train_set.pixels[i : min(i + 512, n_real)], cfg))
            for i in range(0, n_real, 512)
        ]
    )
    train_acc = float(np.mean(train_pred == train_set.labels[:n_real]))
    accuracy, known_acc, per_class, n_test, unseen = None, None, {}, 0, 0
    retention, rejection = None, None
    test_neg, test_set = data.test_negatives, data.test_set
    if test_neg is not None and len(test_neg.labels):
        _, sign_p = predict_classes(
            model, torch.from_numpy(test_neg.pixels).float().div_(255.0), sign=True
        )
        rejection = float(np.mean(sign_p < 0.5))
    if test_set is not None and len(test_set.labels):
        crops = torch.from_numpy(test_set.pixels).float().div_(255.0)
        pred, sign_p = predict_classes(model, crops, sign=True)
        retention = float(np.mean(sign_p >= 0.5))
        truth = test_set.labels
        n_test, unseen = len(truth), int((truth < 0).sum())
        accuracy = float(np.mean((truth >= 0) & (pred == truth)))
        if (truth >= 0).any():
            known_acc = float(np.mean(pred[truth >= 0] == truth[truth >= 0]))
        per_class = per_class_accuracy(test_set.names, truth, pred)
    return {
        "test_accuracy": accuracy,
        "test_accuracy_known_classes": known_acc,
        "train_accuracy": train_acc,
        "n_test_crops": n_test,
        "n_test_unseen_class": unseen,
        "per_class": per_class,
        # background class: share of held-out sign crops still called a sign, and of held-out
        # mined false positives called background (both at p(sign) 0.5)
        "sign_retention": retention,
        "background_rejection": rejection,
    }
