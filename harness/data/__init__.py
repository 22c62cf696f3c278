"""Demonstration datasets: the oracle's rollouts as a zarr store, cached by parameters.

Layout of one dataset (one directory, zarr format v3 with zarr 3, v2 with zarr 2):

    root attrs  format = "fold-harness-demos", format_version = 3,
                parameters (generation parameters: task, split, episodes, seed, sim preset,
                camera, ...), versions (software), num_episodes, episode_steps (S per
                episode), training_steps (per episode, the indices of its demonstration
                steps), files (checksum manifest); the index is written last, so only a
                finished store has it
    episodes/000000 ...  one group per episode, holding every step of its plan
        attrs   task, subtask, split, seed, instructions, step_subtasks, step_indices
                (0..S-1), training (bool per step: a demonstration step), cloth (dict),
                camera (dict)
        arrays  over the episode's S steps (N vertices may differ between episodes):
                rgb (S,H,W,3) uint8        depth (S,H,W) float32    mask (S,H,W) bool
                    the frame each step acted on
                arm_active (S,2) bool                      per arm ("left", "right")
                arm_pick_px, arm_place_px (S,2,2) float32  (u, v); an idle arm's row is 0
                arm_pick_world, arm_place_world (S,2,3) float64
                positions_before, positions_after (S,N,3) float64
                final_rgb (H,W,3) uint8, final_depth (H,W) float32, final_mask (H,W) bool
                    the frame after the last step

Public API:
    DemoStep, DemoEpisode                 the records (checked on construction)
    DatasetWriter                         atomic writer (context manager, add_episode)
    DemoDataset                           reader: len, episode(i), steps(), training_steps,
                                          training_arms (the arms the taught steps move)
    DatasetError                          every problem with a dataset on disk, one line
    dataset_path_for, find_or_none        the parameter-keyed cache
    software_versions                     a `versions` dict for DatasetWriter
"""

from harness.data.cache import dataset_path_for, find_or_none, parameters_digest
from harness.data.episode import ARMS, FINAL_ARRAYS, STEP_ARRAYS, DemoEpisode, DemoStep
from harness.data.errors import DatasetError
from harness.data.reader import DemoDataset
from harness.data.schema import FORMAT, FORMAT_VERSION
from harness.data.versions import software_versions
from harness.data.writer import DatasetWriter

__all__ = [
    "ARMS",
    "FINAL_ARRAYS",
    "FORMAT",
    "FORMAT_VERSION",
    "STEP_ARRAYS",
    "DatasetError",
    "DatasetWriter",
    "DemoDataset",
    "DemoEpisode",
    "DemoStep",
    "dataset_path_for",
    "find_or_none",
    "parameters_digest",
    "software_versions",
]
