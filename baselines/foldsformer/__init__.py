"""Foldsformer (Mo et al., RA-L 2023): goal-conditioned pick-and-place heatmaps from the
current depth and a demonstration's subgoal frames, with space-time attention.

    method       the light `Method` class (no torch at import: `harness list` loads the
                 entry point); declares the usi and ut splits not applicable
    config       FoldsformerConfig and the tiny / small / paper presets
    inputs       depth -> height-above-table frames, current frame + padded subgoal slots:
                 the one function training and acting share
    data         DemoTorchDataset samples (baselines/common/data.py) with those frames
    model        the space-time blocks (spatial, temporal over subgoals, cross-attention
                 from the current frame) and the two conv heatmap decoders
    official_block  the official code's block on its flat token order (`paper`)
    official     the official train.py's weight names as ours (`load_official`)
    training     Gaussian BCE on the shared trainer, checkpoints
    policy       acting: argmax, the pick snapped to the cloth mask (BiFold's policy)

docs/foldsformer.md says how to train and evaluate it, how `paper` follows the official
code (every difference a named option), and why usi and ut are "n/a".
"""
