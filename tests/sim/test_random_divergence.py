"""A random action sequence that blew the cloth up at dt 1/360 runs clean on the default.

Corner si seed 14 of the `random` policy: at dt 1/360 its third action (a single-vertex
drag of 0.4 m across a folded heap) sent vertices 0.1 m into the ground and stretched an
edge 74x (benchmarks/random_divergence.py found it). The moves are replayed in world
coordinates on the same settled cloth, on the default preset.
"""

import numpy as np
import pytest

from harness.sim.config import get_preset
from harness.sim.isolation import run_isolated
from harness.sim.reference_episodes import replay_world_moves

MOVES = [  # (pick, place) world points as the rollout made them from pixels and depth
    ((-0.10149211804385053, 0.0978014955695287, 0.0020855069160461426),
     (-0.11519529206565025, -0.16795435958284152, 2.2649765014648438e-06)),
    ((0.17394517016207095, -0.10394542072210307, 2.2649765014648438e-06),
     (0.008314360917881541, -0.03043096671774621, 0.024192631244659424)),
    ((-0.09629019028590215, -0.13262611114850673, 0.017506062984466553),
     (0.29833149527833847, -0.11707096912211952, 2.2649765014648438e-06)),
]


@pytest.mark.slow
def test_formerly_diverging_random_drags_stay_physical():
    # in a fresh process: a second episode in one PyBullet process differs (docs/simulator.md)
    x = run_isolated(replay_world_moves, "corner", "si", 14, MOVES, get_preset("default"))
    assert x[:, 2].min() > -0.005
    assert np.abs(x[:, :2]).max() < 0.6
