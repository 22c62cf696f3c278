"""The revision of the oracle's rollouts, the number a developer bumps when they change.

A cache key names the parameters of a computation (the task, seeds, preset, camera); the
code that computes it can change under the same parameters, and then a cache made before
would be reused as this code's. Two revisions cover the code:

- `SIM_BEHAVIOUR_REVISION` (harness/sim/config.py): the simulator, inside `SimConfig.key()`;
- `DEMO_GENERATOR_REVISION` (here): what runs on top of it, the same for the oracle
  references of evaluation and the demonstrations of training: the task plans (tasks/),
  the oracle's actions (harness/methods/oracle.py), the episode loop and its pixel-to-world
  lifting (harness/protocol/episodes.py, harness/protocol/actions.py, harness/camera.py) and
  the dataset writer (harness/demos.py, harness/data/).

Bump one in the change that makes its code compute other bytes; tests/golden/ fails until
then, and until its goldens are regenerated (docs/simulator.md, "Changing behaviour").
"""

from __future__ import annotations

DEMO_GENERATOR_REVISION = 1
#: Keys of this revision carry no revision entry: it is the code that made the caches and
#: runs of the current keys, which has computed the same bytes since, so they stay valid.
FIRST_DEMO_GENERATOR_REVISION = 1


def generator_revision_fields() -> dict[str, int]:
    """The entry the generator's revision adds to a cache key or run identity: none at the
    first revision (those keys are unchanged), `{"generator_revision": N}` after it."""
    if DEMO_GENERATOR_REVISION == FIRST_DEMO_GENERATOR_REVISION:
        return {}
    return {"generator_revision": DEMO_GENERATOR_REVISION}
