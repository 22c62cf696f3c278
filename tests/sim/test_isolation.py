"""Determinism through isolation: one pristine process per episode."""

import math

import numpy as np

from harness.sim.isolation import isolated_map, run_isolated
from harness.sim.reference_episodes import corner_to_center_episode


def test_two_processes_give_bitwise_identical_positions():
    a = run_isolated(corner_to_center_episode)
    b = run_isolated(corner_to_center_episode, rotation_deg=10.0)
    assert np.array_equal(a, b)


def test_episodes_via_isolated_map_are_identical_and_indexed():
    results = dict(isolated_map(corner_to_center_episode, [10.0, 10.0, 25.0], workers=2))
    assert sorted(results) == [0, 1, 2]
    assert np.array_equal(results[0], results[1])
    assert not np.array_equal(results[0], results[2])


def test_isolated_map_yields_every_item_and_reraises():
    # a function the child can import by name (test modules are not importable there)
    expected = {i: math.factorial(i) for i in range(5)}
    assert dict(isolated_map(math.factorial, range(5), workers=3)) == expected
    try:
        dict(isolated_map(math.factorial, ["a"], workers=1))
    except TypeError:
        pass
    else:
        raise AssertionError("the child's TypeError should be re-raised")
