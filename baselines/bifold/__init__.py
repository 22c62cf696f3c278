"""BiFold (Barbany et al.): language-conditioned pick-and-place heatmaps from SigLIP tokens.

    method       the light `Method` classes and their typed config (no torch at import:
                 `harness list` loads the entry point)
    config       BiFoldConfig and the tiny / small / paper presets
    towers       loading the image and text encoders (HF id or local dir, or from
                 scratch), LoRA; the text loading and its frozen-text cache are
                 baselines/common/text.py's
    model        the fusion transformer over [text, context, current image] tokens, with
                 the 1x1-convolution heatmap decoders of baselines/common/decoder.py
    inputs       the frames the network reads when acting (context layout, background)
    data         the training samples: the shared ones, or rebuilt in the official
                 processor's order for `paper` (grey background, end padding, its
                 augmentation)
    official     the official code's names of the `paper` model's weights
    training     loss, the shared trainer, checkpoints
    policy       acting: argmax, pick snapped to the cloth mask
"""
