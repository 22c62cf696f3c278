"""SoftGym's `softgym.utils.pyflex_utils.center_object`, which Deng et al.'s
generate_configs.py calls after a cloth settles."""

from __future__ import annotations

import numpy as np

from harness.compat.softgym import pyflex


def center_object() -> None:
    """Move the cloth so that its horizontal centre is the origin, its heights kept."""
    pos = np.asarray(pyflex.get_positions(), dtype=np.float64).reshape(-1, 4)
    pos[:, [0, 2]] -= pos[:, [0, 2]].mean(axis=0)
    pyflex.set_positions(pos)
