"""SoftGym's environment constructor arguments, sorted into honoured, ignored and refused.

SoftGym's `ClothFoldEnv(**env_kwargs)` passes its keywords through `ClothEnv` to
`FlexEnv` (Xingyu-Lin/softgym: softgym/envs/cloth_fold.py, cloth_env.py, flex_env.py), and
their scripts build `env_kwargs` from `env_arg_dict` (examples/random_env.py). Here every
one of those names is either honoured by `gym_env.ClothFoldEnv`, ignored with a warning
(it asks for something that changes nothing on the harness simulator: a window, a GPU, a
FleX render mode), or refused in one line (it asks for what cannot be done here). An
unknown name is refused too, never a TypeError.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

#: Action modes of SoftGym's ClothEnv that the harness runs: absolute picker targets
#: (PickerPickPlace) and relative picker moves (Picker; picker.py).
ACTION_MODES = ("pickerpickplace", "picker")
#: Names SoftGym accepts that change nothing here, and why (the warning says it).
IGNORED = {
    "headless": "the harness simulator is always headless",
    "render": "frames are rendered on request (get_image, render_image)",
    "device_id": "PyBullet's cloth runs on the CPU",
    "save_cached_states": "no variations are generated, so none are saved",
    "render_mode": "the cloth is rendered as its mesh, FleX's 'cloth' mode",
    "picker_radius": "the harness grasps with its own primitive (picker.py)",
    "picker_threshold": "the harness grasps with its own primitive (picker.py)",
    "particle_radius": "the harness cloth's grid is the sim preset's",
    "deterministic": "reset(config_id=None) draws from the env's seeded generator",
}
#: Values of ignored names that ask for what the harness does anyway: no warning.
ALREADY_SO = {"headless": True, "render_mode": "cloth", "save_cached_states": False}
#: Names ClothFoldEnv takes as its own arguments (gym_env.py), checked there.
OWN = ("cached_states", "observation_mode", "action_mode", "num_picker", "horizon",
       "camera_width", "camera_height", "num_variations", "action_repeat", "sim_preset",
       "seed")
#: The rest of SoftGym's names that are honoured, checked here.
HONOURED = ("cached_states_path", "camera_name", "use_cached_states")


def check_softgym_kwargs(kwargs: Mapping[str, Any]) -> str | None:
    """Check the SoftGym keywords that ClothFoldEnv does not take itself: warn once per
    ignored one, raise a one-line ValueError for an unknown name or a value the harness
    cannot run. Returns `cached_states_path` (SoftGym's name for the pickle), if given."""
    unknown = sorted(set(kwargs) - set(IGNORED) - set(HONOURED))
    if unknown:
        raise ValueError(f"unknown ClothFoldEnv argument {unknown[0]!r}; valid: "
                         + ", ".join([*OWN, *HONOURED, *IGNORED]))
    for name in sorted(set(kwargs) & set(IGNORED)):
        if name in ALREADY_SO and kwargs[name] == ALREADY_SO[name]:
            continue
        warnings.warn(f"SoftGym argument {name}={kwargs[name]!r} is ignored: "
                      f"{IGNORED[name]}", stacklevel=3)
    if kwargs.get("camera_name", "default_camera") != "default_camera":
        raise ValueError(f"camera_name {kwargs['camera_name']!r} is not supported; valid: "
                         "'default_camera' (straight down)")
    if not kwargs.get("use_cached_states", True):
        raise ValueError("use_cached_states=False is not supported (the harness cannot "
                         "generate SoftGym variations); valid: True, with cached states")
    return kwargs.get("cached_states_path")


def check_action_mode(mode: str) -> str:
    if mode not in ACTION_MODES:
        raise ValueError(f"action_mode {mode!r} is not supported; valid: "
                         + ", ".join(ACTION_MODES))
    return mode
