"""What every learned method shares: heatmaps, augmentation, checkpoints, the trainer.

Torch-only: this package imports torch, numpy, safetensors, the standard library and
`harness.data`, `harness.types`, `harness.camera` and the observation builder
(`harness.demo_observations`), never the evaluation protocol
(harness.evaluation, harness.episodes, harness.sim, harness.cli, tasks), so a method's
training code cannot reach into what it is evaluated on. tests/baselines/common/
test_imports.py keeps it so.

Submodules are imported explicitly (`from baselines.common.heatmaps import ...`), so that
`import baselines.common` itself stays free of torch for the light Method plugins:

    heatmaps     Gaussian targets, masked argmax, soft-argmax, rotated crops (pixel
                 convention: (u, v) = (column, row), pixel centres at +0.5)
    augment      rotation and shift of an image stack with its pixel labels, seeded
    checkpoint   save_checkpoint / read_checkpoint / load_checkpoint (safetensors)
    trainer      TrainerConfig, train(): seeded loop, resume, CSV/TensorBoard logs
    data         DemoTorchDataset: training steps as evaluation's observations, mixed
                 tasks, context and subgoal windows, augmentation, validation split
"""
