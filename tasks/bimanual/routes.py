"""The folding sequences ("routes") of the bimanual tasks, as keypoint moves per arm.

A route is a named sequence of steps; a step gives each arm's move (pick keypoint, target
keypoint, gamma: Deng's oracle rule, `tasks.plan.ArmPlan`) or None for an idle arm. Keypoint
ids are those of `tasks.bimanual.keypoints` (`harness/sim/outlines.py`).

Conventions (ours: the paper's human demonstrations have none to copy):

* a two-arm fold holds the two ends of an edge and lays them on the two ends of the
  opposite edge (gamma 1.0). Folding across a vertical line (left <-> right), the left arm
  holds the upper end; folding across a horizontal line (top <-> bottom), the left arm
  holds the image-left end;
* a second fold picks the vertex on top of a stack: after a first fold, the folded-over
  keypoint lies on its target, and the simulator's picker grasps the vertex nearest its
  centre, which is the upper one (`harness/sim/pybullet_backend.py`, `_grasp_nearest`).
  The instruction is annotated from the vertex actually held, so its words are those of
  the folded-over part (labels travel with the vertices, as the paper's NOCS do): after the
  trousers' left leg is folded over the right, the waist is "top left";
* a one-arm step acts with the arm on the side of the part it moves;
* a refinement (T-shirt) pulls a hem corner outward by a tenth of the hem (gamma -0.1
  towards the other corner): pick and place share their location, so Algorithm 1 makes it
  the paper's "refine" kind. It comes after the sleeves, never first, as in the paper.
"""

from __future__ import annotations

Move = tuple[int, int, float]  # (pick keypoint, target keypoint, gamma)
Step = tuple[Move | None, Move | None]  # (left arm, right arm)
Route = tuple[str, tuple[Step, ...]]


def two(lp: int, lt: int, rp: int, rt: int, gamma: float = 1.0) -> Step:
    return (lp, lt, gamma), (rp, rt, gamma)


def left(p: int, t: int, gamma: float = 1.0) -> Step:
    return (p, t, gamma), None


def right(p: int, t: int, gamma: float = 1.0) -> Step:
    return None, (p, t, gamma)


def _chain(first: dict[str, tuple[Step, ...]],
           second: dict[str, dict[str, tuple[Step, ...]]]) -> tuple[Route, ...]:
    """Every first fold followed by every second fold defined after it."""
    return tuple((f"{a}, then {b}", steps_a + steps_b)
                 for a, steps_a in first.items() for b, steps_b in second[a].items())


def _tshirt() -> tuple[Route, ...]:
    sleeves = {"both sleeves together": (two(2, 3, 5, 4),),
               "left sleeve, right sleeve": (left(2, 3), right(5, 4)),
               "right sleeve, left sleeve": (right(5, 4), left(2, 3))}
    refine = {"": (), "refine bottom left": (left(6, 7, -0.1),),
              "refine bottom right": (right(7, 6, -0.1),)}
    final = {"bottom to top": two(6, 0, 7, 1), "top to bottom": two(0, 6, 1, 7),
             "left to right": two(0, 1, 6, 7), "right to left": two(1, 0, 7, 6)}
    return tuple((", ".join(p for p in (s, r, f) if p), sleeves[s] + refine[r] + (final[f],))
                 for s in sleeves for r in refine for f in final)


def _trousers() -> tuple[Route, ...]:
    first = {"left to right": (two(0, 3, 4, 7),), "right to left": (two(3, 0, 7, 4),)}
    second = {
        "left to right": {"waist to hem": (two(1, 5, 0, 4),), "hem to waist": (two(5, 1, 4, 0),),
                          "waist to hem with one arm": (right(0, 4),)},
        "right to left": {"waist to hem": (two(3, 7, 2, 6),), "hem to waist": (two(7, 3, 6, 2),),
                          "waist to hem with one arm": (left(3, 7),)},
    }
    return _chain(first, second)


def _skirt() -> tuple[Route, ...]:
    first = {"left to right": (two(0, 3, 4, 7),), "right to left": (two(3, 0, 7, 4),),
             "bottom to top": (two(4, 0, 7, 3),), "top to bottom": (two(0, 4, 3, 7),)}
    second = {
        "left to right": {"hem to waist": (two(5, 1, 4, 0),)},
        "right to left": {"hem to waist": (two(7, 3, 6, 2),)},
        "bottom to top": {"left to right with one arm": (left(4, 7),),
                          "right to left with one arm": (right(7, 4),)},
        "top to bottom": {"left to right with one arm": (left(0, 3),),
                          "right to left with one arm": (right(3, 0),)},
    }
    return _chain(first, second)


def _top() -> tuple[Route, ...]:
    first = {"bottom to top": (two(5, 1, 6, 2),), "top to bottom": (two(1, 5, 2, 6),),
             "left to right": (two(0, 3, 4, 7),), "right to left": (two(3, 0, 7, 4),)}
    second = {
        "bottom to top": {"left to right": (two(5, 6, 0, 3),),
                          "right to left": (two(6, 5, 3, 0),)},
        "top to bottom": {"left to right": (two(0, 3, 1, 2),),
                          "right to left": (two(3, 0, 2, 1),)},
        "left to right": {"bottom to top": (two(5, 1, 4, 0),)},
        "right to left": {"bottom to top": (two(7, 3, 6, 2),)},
    }
    return _chain(first, second)


def _towel() -> tuple[Route, ...]:
    first = {"top to bottom": (two(0, 6, 2, 8),), "bottom to top": (two(6, 0, 8, 2),),
             "left to right": (two(0, 2, 6, 8),), "right to left": (two(2, 0, 8, 6),)}
    second = {
        "top to bottom": {"left to right": (two(3, 5, 0, 2),),
                          "right to left": (two(5, 3, 2, 0),),
                          "left to right with one arm": (left(3, 5),)},
        "bottom to top": {"left to right": (two(6, 8, 3, 5),),
                          "right to left": (two(8, 6, 5, 3),),
                          "left to right with one arm": (left(3, 5),)},
        "left to right": {"top to bottom": (two(1, 7, 0, 6),),
                          "bottom to top": (two(7, 1, 6, 0),),
                          "top to bottom with one arm": (right(1, 7),)},
        "right to left": {"top to bottom": (two(2, 8, 1, 7),),
                          "bottom to top": (two(8, 2, 7, 1),),
                          "top to bottom with one arm": (left(1, 7),)},
    }
    return _chain(first, second)


#: Per cloth kind, every route an episode may draw (in a fixed order: part of the seed rule).
ROUTES: dict[str, tuple[Route, ...]] = {
    "tshirt": _tshirt(), "trousers": _trousers(), "skirt": _skirt(), "top": _top(),
    "rectangle": _towel(),
}
