"""What every learned method shares: config options, the text tower, the fusion transformer,
the heatmap decoder, heatmaps, augmentation, checkpoints and their releases, the trainer
and the policy skeleton.

Torch-only: this package imports torch, numpy, safetensors, transformers (the text tower),
the standard library and `harness.data`, `harness.types`, `harness.camera`, the
observation builder (`harness.protocol.demo_observations`), the Policy interface
(`harness.methods.base`) and the release format (`harness.methods.release`), never the
evaluation protocol (harness.evaluation, harness.protocol.episodes, harness.sim,
harness.cli, tasks), so a method's training code cannot reach into what it is evaluated
on. tests/baselines/common/
test_imports.py keeps it so.

Submodules are imported explicitly (`from baselines.common.heatmaps import ...`), so that
`import baselines.common` itself stays free of torch for the light Method plugins:

    learned      LearnedMethod: the Method skeleton every learned baseline declares
                 itself with (config class, presets, learner module); build, train,
                 save, load and act the same way for all (no torch at import)
    learner      Learner: what a method supplies (model, loss, samples view, act)
    policy       LearnedPolicy: a trained network's policy, one forward pass of one
                 shape per 8 observations, its save and describe
    readout      the shared read-outs from network outputs to actions and picture maps
    arms         two arms: which arms act when a two-arm model reads out (an idle arm's
                 maps trained towards zero, or the instruction's one-arm suffix)
    options      TrainingOptions, TextOptions, FusionOptions: the config fields every
                 method's config inherits (plain data, no torch); TrainingOptions is
                 the trainer's config, each method declaring its own later options
    trainer      TrainingRun (seed, device, logging), train(): seeded loop, resume,
                 CSV/TensorBoard logs; train_method(): train, resume and reload
    data         DemoTorchDataset: training steps as evaluation's observations, mixed
                 tasks, context and subgoal windows, augmentation, validation split;
                 SampleView and split_views: a method's per-sample view of it
    image_metrics  the BiFold paper's Table II metrics (AP at t px, KP-MSE, quantile)
                 of every arm's maps against a demonstration step (numpy only)
    heatmaps     Gaussian targets, masked argmax, rotated crops (pixel convention:
                 (u, v) = (column, row), pixel centres at +0.5)
    augment      rotation and shift of an image stack with its pixel labels, seeded
    checkpoint   save_checkpoint / read_checkpoint / load_checkpoint (safetensors)
    release      export_release / load_release: a training directory's release (the
                 trained tensors less those the config rebuilds; harness export)
    decoder      HeatmapDecoder: BiFold's 1x1-conv head with x2 upsampling, which Deng,
                 Foldsformer and BiFold share
    text         the text tower: loading (HF id, local dir, bundled MiniLM, random) and
                 TextEncoder, its per-instruction cache when frozen
    fusion       the fusion transformer encoder over the modalities' tokens
    synthetic    synthetic observations for the act_batch tests and benchmarks
"""
