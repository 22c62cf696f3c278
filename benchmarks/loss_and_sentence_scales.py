"""The two measurements behind the `small` presets' loss and sentence choices, printed.

Why: Deng's pick loss and CLIPort's sentence pooling were chosen from these numbers
(README.md "Deng et al.", "The pick loss"; docs/cliport.md "The sentence"); this script
is the run that gives them, so they can be re-made rather than trusted.

1. Loss scales: the place head's mean BCE against the shared sigma = 5 px Gaussian on a
   224 x 224 map (perfect, constant, and perfect but 40 px off) beside a cross-entropy
   over 200 points at chance (ln 200), the pick loss the first Deng run used.
2. Word order: the cosine similarity of MiniLM's mean sentence embeddings of instructions
   one word order apart, and a linear probe's accuracy at telling which direction each of
   36 "from A to B" instructions starts from, on the mean embeddings and on CLIPort
   small's learned attention pooling (`sentence_pooling: "attention"`).

    python benchmarks/loss_and_sentence_scales.py
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import torch
import torch.nn.functional as F

from baselines.cliport.config import PRESETS
from baselines.cliport.text import SentenceEncoder
from baselines.common.heatmaps import gaussian_targets

SIZE, SIGMA, POINTS = 224, 5.0, 200
DIRECTIONS = ["left", "right", "top", "bottom"]
TEMPLATES = ("Crease the cloth in half from {} to {}.", "Make a fold in the cloth from {} to {}.",
             "Halve the cloth by folding it from {} to {}.")
PAIRS = [("Crease the cloth in half from left to right.",
          "Crease the cloth in half from right to left."),
         ("Fold the top right corner of the fabric towards the bottom left.",
          "Fold the bottom left corner of the fabric towards the top right."),
         ("Crease the cloth in half from left to right.",
          "Fold the top right corner of the fabric towards the bottom left.")]


def loss_scales() -> None:
    target = gaussian_targets(torch.tensor([[112.0, 112.0]]), SIZE, SIZE, SIGMA)
    shifted = gaussian_targets(torch.tensor([[152.0, 112.0]]), SIZE, SIZE, SIGMA)
    as_logits = lambda t: torch.logit(t.clamp(1e-4, 1 - 1e-4))  # noqa: E731
    constant = torch.full_like(target, torch.logit(target.mean()).item())
    print("| loss | value |\n|---|---:|")
    for name, logits in (("place BCE, perfect map", as_logits(target)),
                         ("place BCE, constant map", constant),
                         ("place BCE, perfect map 40 px off", as_logits(shifted))):
        print(f"| {name} | {F.binary_cross_entropy_with_logits(logits, target).item():.4f} |")
    print(f"| pick cross-entropy over {POINTS} points at chance | {math.log(POINTS):.2f} |")


def probe_accuracies(features, labels: torch.Tensor, trainable: list,
                     at: tuple[int, ...] = (20, 40, 60)) -> list[float]:
    """A linear probe (plus `trainable`) fitted by full-batch Adam at lr 1e-3; its training
    accuracy after each step count in `at`."""
    torch.manual_seed(0)
    head = torch.nn.Linear(features().shape[-1], int(labels.max()) + 1)
    opt = torch.optim.Adam(list(head.parameters()) + trainable, 1e-3)
    accuracies = []
    for step in range(1, max(at) + 1):
        loss = F.cross_entropy(head(features()), labels)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step in at:
            with torch.no_grad():
                accuracies.append((head(features()).argmax(1) == labels).float().mean().item())
    return accuracies


def word_order() -> None:
    small = PRESETS["small"]
    native = SentenceEncoder(replace(small, sentence_pooling="native")).eval()
    print("\n| sentence A | sentence B | cosine of MiniLM's mean embeddings |\n|---|---|---:|")
    for a, b in PAIRS:
        with torch.no_grad():
            e = F.normalize(native([a, b]), dim=-1)
        print(f"| {a} | {b} | {float(e[0] @ e[1]):.3f} |")
    sentences, starts = [], []
    for template in TEMPLATES:
        for a, b in itertools.permutations(DIRECTIONS, 2):
            sentences.append(template.format(a, b))
            starts.append(DIRECTIONS.index(a))
    labels = torch.tensor(starts)
    with torch.no_grad():
        mean = F.normalize(native(sentences), dim=-1)
    torch.manual_seed(0)
    pooled = SentenceEncoder(small).train()
    print(f"\nprobe on {len(sentences)} instructions: which direction comes first "
          "(accuracy after 20 / 40 / 60 Adam steps)")
    print("| sentence | accuracy |\n|---|---|")
    rows = (("MiniLM's mean embedding", probe_accuracies(lambda: mean, labels, [])),
            ("learned attention pooling (small)",
             probe_accuracies(lambda: pooled(sentences), labels,
                              list(pooled.pooling.parameters()))))
    for name, acc in rows:
        print(f"| {name} | {' / '.join(f'{100 * a:.0f} %' for a in acc)} |")


if __name__ == "__main__":
    loss_scales()
    word_order()
