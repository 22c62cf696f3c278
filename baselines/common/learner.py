"""What a learned method supplies to the shared skeleton (baselines/common/learned.py): its
network, its loss, its view of the shared training samples and how it acts.

Each method's `learner.py` holds one `Learner` named `LEARNER`; its `method.py` names that
module, so that the light Method class imports none of torch until a model is needed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from torch import nn
from torch.utils.data import Dataset

from baselines.common.data import DemoTorchDataset
from baselines.common.image_metrics import Prediction
from baselines.common.official_weights import OfficialNames
from baselines.common.readout import Maps
from baselines.common.trainer import LossFn
from harness.types import Action, Observation

C = TypeVar("C")  # the method's config dataclass (a TrainingOptions)

# (model, config, observations) -> (one action per observation, the last one's maps)
Act = Callable[[Any, Any, Sequence[Observation]], tuple[list[Action], Callable[[], Maps]]]
# (model, config, observations) -> per observation, every arm's maps and read-out
Predict = Callable[[Any, Any, Sequence[Observation]], list[Prediction]]


@dataclass(frozen=True)
class Learner(Generic[C]):
    """The torch side of a learned method.

    name: the policy's name in `describe()`.
    model(config, context_frames, loading): the network, its initial weights drawn from
    torch's global RNG (the skeleton seeds it first); `loading` is True when a checkpoint's
    weights go in next (Deng's pretrained graph encoder is then not read from its file).
    loss(config): `loss_fn(model, batch)` for the shared trainer.
    samples(base, config): the method's per-sample view of the shared DemoTorchDataset
    (baselines/common/data.py `SampleView`); None trains on the shared samples as they are.
    reads_rgb: False for a network that reads no RGB, whose samples then carry none (and
    skip its augmentation).
    act(model, config, observations): ONE forward pass for all the observations, in eval
    mode without gradient, then the read-out (baselines/common/readout.py); returns the
    actions and a function giving the last observation's picture maps. The policy calls
    it with one observation at a time (baselines/common/policy.py says why).
    official(config, model): how a state_dict saved by the method's official code names
    this model's weights (baselines/common/official_weights.py); None where the method
    has no official code to bring weights from.
    two_arms(config): the config to train with on a dataset whose steps move the left
    arm too (the bimanual tasks, docs/bimanual.md): the method's two-arm heads; None
    where the method acts with one arm only, and such a dataset is refused.
    predict(model, config, observations): like `act`, but every arm's maps and read-out
    pixels (baselines/common/image_metrics.py), for the paper's image metrics
    (benchmarks/image_metrics.py); None where the method gives no maps to score.
    """

    name: str
    model: Callable[[C, int, bool], nn.Module]
    loss: Callable[[C], LossFn]
    act: Act
    samples: Callable[[DemoTorchDataset, C], Dataset] | None = None
    reads_rgb: bool = True
    official: Callable[[C, nn.Module], OfficialNames] | None = None
    two_arms: Callable[[C], C] | None = None
    predict: Predict | None = None
