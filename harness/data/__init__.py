"""Demonstration datasets: the oracle's rollouts as a zarr store, cached by parameters.

Layout of one dataset (one directory, zarr format v3 with zarr 3, v2 with zarr 2):

    root attrs  format = "fold-harness-demos", format_version = 1,
                parameters (generation parameters: task, split, episodes, seed, sim preset,
                camera, ...), versions (software), num_episodes, episode_steps (S per
                episode: the reader's index, written last, so only a finished store has it)
    episodes/000000 ...  one group per episode
        attrs   task, subtask, split, seed, instructions (one per step), step_subtasks,
                cloth (dict), camera (dict)
        arrays  over the episode's S steps (N vertices may differ between episodes):
                rgb (S,H,W,3) uint8        depth (S,H,W) float32    mask (S,H,W) bool
                pick_px, place_px (S,2) float32 (u, v)
                pick_world, place_world (S,3) float64
                positions_before, positions_after (S,N,3) float64

Public API:
    DemoStep, DemoEpisode                 the records (checked on construction)
    DatasetWriter                         atomic writer (context manager, add_episode)
    DemoDataset                           reader: len, episode(i), steps(), num_steps
    DatasetError                          every problem with a dataset on disk, one line
    dataset_path_for, find_or_none        the parameter-keyed cache
    software_versions                     a `versions` dict for DatasetWriter
"""

from harness.data.cache import dataset_path_for, find_or_none, parameters_digest
from harness.data.episode import STEP_ARRAYS, DemoEpisode, DemoStep
from harness.data.errors import DatasetError
from harness.data.reader import DemoDataset
from harness.data.schema import FORMAT, FORMAT_VERSION
from harness.data.versions import software_versions
from harness.data.writer import DatasetWriter

__all__ = [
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
