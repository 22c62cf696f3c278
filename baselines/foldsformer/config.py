"""Foldsformer's options and its presets, as plain JSON-able data (no torch here).

`paper` is what the authors' code computes (Murkey8895/foldsformer: train.yaml's 224 px,
16 px patches, width 256, 8 space-time blocks of 16 heads, MLP ratio 4, drop path 0.1, Adam
at 1e-4, batch 12, 20 epochs, float32; and Model/net.py's blocks, quirks included, each one
a named option below; docs/foldsformer.md, "Against the official code"); `small` is what
trains on a 2-core CPU inside the time budget (benchmarks/bifold_speed.py --method
foldsformer measures it); `tiny` is for the tests. The options' dataclass defaults are the
behaviour `small` and `tiny` were trained with, so their checkpoints keep their bits.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

from baselines.common.options import (
    HEATMAP_LOSSES,
    SMALL_RECIPE,
    TrainingOptions,
    check_at_least,
    check_choice,
    check_fraction,
    check_multiple,
)

# the longest episode of the five tasks (Corner and T-shirt: 4 steps): every subgoal of
# every task has a slot, and shorter episodes are padded (and masked) to it
SUBGOAL_SLOTS = 4

# The options' values: the first of each is the dataclass default (ours), the other the
# official code's (docs/foldsformer.md, "Against the official code").
FRAME_VALUES = ("height", "masked_depth")
SUBGOAL_LAYOUTS = ("steps", "official")
AUGMENT_FRAMES = ("all", "current")
BLOCKS = ("ours", "official")
TOKEN_LAYOUTS = ("frames", "official")
FUSION_SCALES = ("head", "width")
WEIGHT_INITS = ("torch", "official")
DECODER_ACTIVATIONS = ("relu", "none")
TARGET_CENTRES = ("subpixel", "pixel")

# the official camera (generate_configs.py: softgym's camera at 0.65 m, looking down) and
# its depth PNGs' step (uint8 of depth x 255: 1/255 m)
OFFICIAL_CAMERA_M = 0.65
OFFICIAL_DEPTH_QUANTUM_M = 1.0 / 255.0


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

    The options where the official code differs from ours (the first value of each is the
    default, ours; `paper` sets the official one; docs/foldsformer.md says why each exists):

    frame_value: "height" (height above the table / height_scale_m) or "masked_depth" (the
        official ClothDataSet.preprocess: the depth on the cloth, 0 on the table).
    depth_camera_m: for masked_depth, the camera height the depth is measured from (0: the
        observation's own camera; the official camera is at 0.65 m).
    depth_quantum_m: for masked_depth, the depth's step (0: none; the official depth PNGs
        hold depth x 255 as uint8: 1/255 m); the current frame in acting is not quantised,
        as the official eval.py renders it.
    subgoal_layout: "steps" (subgoal_slots frames after each step, zero-padded, masked) or
        "official" (subgoal_slots + 1 frames: the episode's first frame, then the frames
        after each step, stretched by repetition as eval.py's frames_idx; no mask).
    augment_frames: "all" (the shared augmentation moves every frame and the labels) or
        "current" (the official ClothDataSet: only the current frame and the labels, by an
        integer angle and shift in [-5, 5]).
    block: "ours" (pre-norm nn.MultiheadAttention blocks, masked) or "official" (the
        official Block: TimeSformer attention without qkv bias, temporal_fc, the fusion
        attention on unnormalised tokens with a norm after it, stochastic depth per token
        group). token_layout and fusion_scale apply to the official block only:
    token_layout: "frames" (every residual added to its own token) or "official" (the
        official Block slices the (patch, frame)-ordered tokens as if frame-ordered, so
        its temporal and fusion residuals land on other tokens, and the read-out takes the
        first and last N tokens).
    fusion_scale: "head" (attention logits / sqrt(head width)) or "width" (the official
        ScaledDotProductAttention's / sqrt(width)).
    weight_init: "torch" (the modules' defaults, trunc-normal position and time) or
        "official" (trunc-normal 0.02 linears with zero biases, temporal_fc zeroed, the time
        embedding zeros; convolutions torch's).
    decoder_activation: "relu" (between the decoder's 1x1 convolutions) or "none" (the
        official Decoder: no activation).
    target_centre: "subpixel" (the Gaussian at the label) or "pixel" (at the label's pixel,
        as the official make_gaussmap rounds it).

    heatmap_loss: "bce" (the paper's and the official code's: BCE of the pick map plus BCE
    of the place map) or "cross_entropy", the `small` recipe's (baselines/common/options.py
    `SMALL_RECIPE`): each map's cross-entropy over its pixels.

    They came after the first checkpoints: one that lacks them trained with their defaults
    (`later_options`, baselines/common/options.py).
    """

    later_options: ClassVar[tuple[str, ...]] = (
        *TrainingOptions.later_options, "frame_value", "depth_camera_m", "depth_quantum_m",
        "subgoal_layout", "augment_frames", "block", "token_layout", "fusion_scale",
        "weight_init", "decoder_activation", "target_centre", "heatmap_loss")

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
    frame_value: str = "height"
    depth_camera_m: float = 0.0
    depth_quantum_m: float = 0.0
    subgoal_layout: str = "steps"
    augment_frames: str = "all"
    block: str = "ours"
    token_layout: str = "frames"
    fusion_scale: str = "head"
    weight_init: str = "torch"
    decoder_activation: str = "relu"
    target_centre: str = "subpixel"
    heatmap_loss: str = "bce"

    @property
    def frames(self) -> int:
        """The frames the network takes: the current one and the subgoal slots (with the
        episode's first frame ahead of them in the official layout)."""
        return 1 + self.subgoal_slots + (self.subgoal_layout == "official")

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
        for name, valid in (("frame_value", FRAME_VALUES), ("subgoal_layout", SUBGOAL_LAYOUTS),
                            ("augment_frames", AUGMENT_FRAMES), ("block", BLOCKS),
                            ("token_layout", TOKEN_LAYOUTS), ("fusion_scale", FUSION_SCALES),
                            ("weight_init", WEIGHT_INITS),
                            ("decoder_activation", DECODER_ACTIVATIONS),
                            ("target_centre", TARGET_CENTRES),
                            ("heatmap_loss", HEATMAP_LOSSES)):
            check_choice(name, getattr(self, name), valid)
        for name in ("depth_camera_m", "depth_quantum_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be 0 or positive (got {getattr(self, name)})")


PRESETS: dict[str, FoldsformerConfig] = {
    "tiny": FoldsformerConfig(image_size=64, patch_size=16, width=32, layers=1, heads=2,
                              drop_path=0.0, epochs=1, batch_size=4, lr=1e-3,
                              val_fraction=0.0),
    # The CPU preset (docs/foldsformer.md, "Speed and the small budget"): the frames seen at
    # 160 px (10 x 10 patches, BiFold small's input), 4 blocks 128 wide with 4 heads instead
    # of 8 x 256 x 16, no stochastic depth (4 blocks, 15 epochs), batch 8, and the `small`
    # recipe (baselines/common/options.py `SMALL_RECIPE`). About 130 ms a sample on 2 idle
    # cores, half of it the shared dataset's decoding: about 40 minutes for the 1,183
    # samples of --task all --demos 100.
    "small": FoldsformerConfig(image_size=160, patch_size=16, width=128, layers=4, heads=4,
                               drop_path=0.0, batch_size=8, heatmap_loss="cross_entropy",
                               **SMALL_RECIPE),
    # The official computation (docs/foldsformer.md, "Against the official code"): train.yaml's
    # sizes and training (the dataclass defaults), and every option at the official code's
    # value, float32 as its train.py.
    "paper": FoldsformerConfig(
        frame_value="masked_depth", depth_camera_m=OFFICIAL_CAMERA_M,
        depth_quantum_m=OFFICIAL_DEPTH_QUANTUM_M, subgoal_layout="official",
        augment_frames="current", block="official", token_layout="official",
        fusion_scale="width", weight_init="official", decoder_activation="none",
        target_centre="pixel", precision="fp32"),
}


def offline_paper() -> FoldsformerConfig:
    """The `paper` preset, built offline: Foldsformer loads no pretrained tower and no
    tokenizer (it reads no instruction), so it is `paper` itself, at full size with random
    weights (benchmarks/paper_presets.py builds it on the CPU)."""
    return replace(PRESETS["paper"])
