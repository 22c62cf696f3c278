"""Foldsformer's options and its presets, as plain JSON-able data (no torch here).

`paper` is the published model (the authors' train.yaml: 224 px, 16 px patches, width 256,
8 space-time blocks of 16 heads, MLP ratio 4, drop path 0.1, Adam at 1e-4, batch 12, 20
epochs; docs/foldsformer.md); `small` is what trains on a 2-core CPU inside the time budget
(benchmarks/bifold_speed.py --method foldsformer measures it); `tiny` is for the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

from baselines.common.options import (
    TrainingOptions,
    check_at_least,
    check_fraction,
    check_multiple,
)

# the longest episode of the five tasks (Corner and T-shirt: 4 steps): every subgoal of
# every task has a slot, and shorter episodes are padded (and masked) to it
SUBGOAL_SLOTS = 4


@dataclass(frozen=True)
class FoldsformerConfig(TrainingOptions):
    """Every option of the model and its training; the training options are the shared
    ones (baselines/common/options.py), with the paper's values.

    image_size / patch_size: every frame (the current depth and each subgoal) is resized
    to image_size and cut into patch_size patches. width, layers, heads, mlp_ratio: the
    space-time blocks. dropout: on attention weights and the MLP; drop_path: the
    stochastic-depth rate of the last block (rising linearly from 0 over the blocks, as in
    the paper). subgoal_slots: subgoal frames the model takes (episodes with fewer are
    padded and masked; more are refused). height_scale_m: heights above the table are
    divided by it, so a folded layer of cloth is of order 1.
    """

    image_size: int = 224
    patch_size: int = 16
    width: int = 256
    layers: int = 8
    heads: int = 16
    mlp_ratio: float = 4.0
    dropout: float = 0.0
    drop_path: float = 0.1
    subgoal_slots: int = SUBGOAL_SLOTS
    height_scale_m: float = 0.02
    epochs: int = 20
    batch_size: int = 12
    lr: float = 1e-4

    def __post_init__(self) -> None:
        super().__post_init__()
        check_at_least(self, ("image_size", "patch_size", "width", "layers", "heads",
                              "subgoal_slots"))
        check_multiple(self, "image_size", of="patch_size")
        if self.patch_size & (self.patch_size - 1):
            raise ValueError(f"patch_size must be a power of two for the decoders "
                             f"(got {self.patch_size})")
        check_multiple(self, "width", of="heads")
        check_fraction(self, ("dropout", "drop_path"))
        if not self.height_scale_m > 0:
            raise ValueError(f"height_scale_m must be positive (got {self.height_scale_m})")


PRESETS: dict[str, FoldsformerConfig] = {
    "tiny": FoldsformerConfig(image_size=64, patch_size=16, width=32, layers=1, heads=2,
                              drop_path=0.0, epochs=1, batch_size=4, lr=1e-3,
                              val_fraction=0.0),
    # The CPU preset (docs/foldsformer.md, "Speed and the small budget"): the frames seen at
    # 160 px (10 x 10 patches, BiFold small's input), 4 blocks 128 wide with 4 heads instead
    # of 8 x 256 x 16, no stochastic depth (4 blocks, 15 epochs), and BiFold small's 15
    # epochs, batch 8, lr 3e-4. About 130 ms a sample on 2 idle cores, half of it the
    # shared dataset's decoding: about 40 minutes for the 1,183 samples of --task all
    # --demos 100.
    "small": FoldsformerConfig(image_size=160, patch_size=16, width=128, layers=4, heads=4,
                               drop_path=0.0, epochs=15, batch_size=8, lr=3e-4),
    "paper": FoldsformerConfig(),
}
