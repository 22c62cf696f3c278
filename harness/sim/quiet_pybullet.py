"""PyBullet, imported without its C-level "pybullet build time" banner on stderr.

Every fresh episode process would print it once, burying the progress bars, so the
import runs with file descriptor 2 pointed at /dev/null. Import pybullet from here.
"""

from __future__ import annotations

import os
import sys

sys.stderr.flush()
_saved = os.dup(2)
try:
    with open(os.devnull, "w") as _devnull:
        os.dup2(_devnull.fileno(), 2)
        import pybullet
finally:
    os.dup2(_saved, 2)
    os.close(_saved)

__all__ = ["pybullet"]
