"""The BiFold paper's offline image metrics (its Table II): AP at 5/10/20/50 px, KP-MSE and
the quantile of the ground truth in the predicted map, over demonstration steps.

Definitions, and where ours differ from the official code (Barbany/bifold,
bifold/metrics/__init__.py: `AveragePrecision`, `KeypointMSE`, `QuantileProb`), are in
docs/protocol.md, "Image metrics (Table II)". In short, per keypoint, a keypoint being one
arm's pick or place (the official `Action` fields left_pick, right_pick, left_place,
right_place; a one-arm model has the right arm's two):

* AP_t: a hit when the arm acts in the demonstration and the predicted pixel lies strictly
  within t px of it, or when the arm is idle there and the model leaves it idle; percent
  of every keypoint, idle arms included.
* KP-MSE: the mean Euclidean distance in pixels (not squared, as the official code) from
  the demonstrated pixel to the arm's read-out pixel, over the keypoints of acting arms.
* Quantile: the empirical CDF of the predicted map's scores at the demonstrated pixel's
  score, the share of the map that scores no higher (100 % at the argmax); mean over
  the keypoints of acting arms, in percent. A pick scored over candidate points (Deng et
  al.'s point cloud) takes the candidate nearest the demonstrated pixel.

Pure numpy: the methods give their maps through `Learner.predict` (baselines/common/
learner.py); benchmarks/image_metrics.py runs it over a checkpoint's held-out steps.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

ARMS = ("left", "right")  # harness.types.ARMS, the dataset's per-arm rows
HEADS = ("pick", "place")
AP_THRESHOLDS_PX = (5, 10, 20, 50)  # the paper's AP_5, AP_10, AP_20, AP_50
METRICS = (*(f"ap_{t}" for t in AP_THRESHOLDS_PX), "kp_mse_px", "quantile")


@dataclass(frozen=True)
class HeadMap:
    """One head's prediction for one arm: its read-out pixel (u, v) (pixel centres at +0.5,
    baselines/common/heatmaps.py) and the scores it was read from, higher is more likely:
    an (H, W) map, or (N,) scores over candidate points whose pixels are `candidates_px`
    (N, 2)."""

    pixel: tuple[float, float]
    scores: np.ndarray
    candidates_px: np.ndarray | None = None


@dataclass(frozen=True)
class ArmPrediction:
    """One arm's prediction: whether the model lets it act, and its pick and place heads
    (read out whether or not it acts, so that a missed arm still has a distance)."""

    acting: bool
    pick: HeadMap
    place: HeadMap


Prediction = dict[str, ArmPrediction]  # per arm name, the arms the model has


@dataclass(frozen=True)
class Truth:
    """One demonstration step: per arm, whether it acts and its pick and place pixels."""

    acting: tuple[bool, bool]
    pick_px: np.ndarray  # (2, 2) (u, v) per arm
    place_px: np.ndarray


@dataclass(frozen=True)
class KeypointScore:
    """What one keypoint contributes: its AP hits per threshold, and for an acting arm its
    distance (px) and quantile (0..1); None for an idle arm."""

    key: str
    hits: tuple[bool, ...]
    distance: float | None
    quantile: float | None


def pixel_centre(uv: Sequence[float]) -> np.ndarray:
    """The centre of the pixel holding `uv`: the official code rounds its targets onto the
    integer grid its predictions lie on; ours lie on pixel centres."""
    return np.floor(np.asarray(uv, float)) + 0.5


def ecdf_at(scores: np.ndarray, index: int | tuple[int, int]) -> float:
    """The empirical CDF of `scores` at the score of `index`: the share of scores at or
    below it (scipy.stats.ecdf's `cdf.evaluate`, which the official `QuantileProb` reads)."""
    values = np.asarray(scores, np.float64)
    return float(np.mean(values <= values[index]))


def head_quantile(head: HeadMap, truth_px: np.ndarray) -> float:
    """The quantile of the demonstrated pixel in one head's scores."""
    scores = np.asarray(head.scores)
    if head.candidates_px is not None:
        distance = np.linalg.norm(np.asarray(head.candidates_px, float) - truth_px, axis=1)
        return ecdf_at(scores, int(np.argmin(distance)))
    if scores.ndim != 2:
        raise ValueError(f"a head's scores must be an (H, W) map or (N,) with candidates_px "
                         f"(got shape {scores.shape})")
    h, w = scores.shape
    col = min(max(int(np.floor(truth_px[0])), 0), w - 1)
    row = min(max(int(np.floor(truth_px[1])), 0), h - 1)
    return ecdf_at(scores, (row, col))


def keypoint_scores(prediction: Prediction, truth: Truth,
                    thresholds: Sequence[float] = AP_THRESHOLDS_PX) -> list[KeypointScore]:
    """Every keypoint of one step: per arm of the model, its pick and its place."""
    unknown = set(prediction) - set(ARMS)
    if unknown or not prediction:
        raise ValueError(f"prediction arms {sorted(prediction)}; valid arms: {', '.join(ARMS)}")
    scores = []
    for arm in (a for a in ARMS if a in prediction):
        row = ARMS.index(arm)
        predicted = prediction[arm]
        for head in HEADS:
            key = f"{arm}_{head}"
            if not truth.acting[row]:  # idle in the demonstration: a hit iff left idle
                scores.append(KeypointScore(key, tuple(not predicted.acting
                                                       for _ in thresholds), None, None))
                continue
            target = pixel_centre((truth.pick_px if head == "pick" else truth.place_px)[row])
            mapped = getattr(predicted, head)
            distance = float(np.linalg.norm(pixel_centre(mapped.pixel) - target))
            hits = tuple(predicted.acting and distance < t for t in thresholds)
            scores.append(KeypointScore(key, hits, distance, head_quantile(mapped, target)))
    return scores


def summarise(scores: Iterable[KeypointScore],
              thresholds: Sequence[float] = AP_THRESHOLDS_PX) -> dict[str, float | int | None]:
    """The six metrics over keypoints pooled (AP and quantile in percent, KP-MSE in px),
    and how many keypoints each rests on; None where nothing was measured."""
    scores = list(scores)
    acting = [s for s in scores if s.distance is not None]
    summary: dict[str, float | int | None] = {}
    for i, t in enumerate(thresholds):
        summary[f"ap_{t:g}"] = (None if not scores else
                                100 * float(np.mean([s.hits[i] for s in scores])))
    summary["kp_mse_px"] = (None if not acting else
                            float(np.mean([s.distance for s in acting])))
    summary["quantile"] = (None if not acting else
                           100 * float(np.mean([s.quantile for s in acting])))
    summary["keypoints"] = len(scores)
    summary["acting_keypoints"] = len(acting)
    return summary
