"""The vocabulary of semantic locations: the words Algorithm 1 of the BiFold paper works on.

A picker's location is a pair of words, one per thresholded axis of the canonical space
(appendix "Language annotations"): vertical "top"/"bottom" and horizontal "left"/"right".
Front/rear is not thresholded, as in the paper. A *common* location (Algorithm 1's output)
is one word, or "vertical horizontal" (e.g. "bottom left") when both pickers agree on both
axes; the word order is the paper's `v + " " + h`.

Left and right are image-left and image-right of the garment in its canonical pose
(world -x is left), the convention of our meshes' keypoint names (`harness/sim/outlines.py`)
and of the unimanual tasks' direction words (docs/protocol.md).
"""

from __future__ import annotations

from dataclasses import dataclass

#: The cloth kinds of `harness/sim/garments.py` (tests check the two lists agree).
CLOTH_KINDS: tuple[str, ...] = ("square", "rectangle", "tshirt", "trousers", "skirt", "top")
VERTICAL: tuple[str, ...] = ("top", "bottom")
HORIZONTAL: tuple[str, ...] = ("left", "right")
OPPOSITE: dict[str, str] = {"top": "bottom", "bottom": "top", "left": "right", "right": "left"}


@dataclass(frozen=True)
class PickerLocation:
    """Where one picker holds the garment: its word on each thresholded axis."""

    vertical: str
    horizontal: str

    def __post_init__(self) -> None:
        check_word(self.vertical, VERTICAL, "vertical location")
        check_word(self.horizontal, HORIZONTAL, "horizontal location")


def check_word(word: str, valid: tuple[str, ...], what: str) -> str:
    if word not in valid:
        raise ValueError(f"unknown {what} {word!r}; valid: {', '.join(valid)}")
    return word


def check_kind(kind: str) -> str:
    if kind not in CLOTH_KINDS:
        raise ValueError(f"unknown garment kind {kind!r}; valid kinds: {', '.join(CLOTH_KINDS)}")
    return kind


def check_location(location: str) -> str:
    """A common location: one axis word, or a vertical word then a horizontal word."""
    words = location.split(" ")
    ok = (len(words) == 1 and words[0] in OPPOSITE) or (
        len(words) == 2 and words[0] in VERTICAL and words[1] in HORIZONTAL
    )
    if not ok:
        raise ValueError(
            f"unknown semantic location {location!r}; valid: one of "
            f"{', '.join(OPPOSITE)}, or '<top|bottom> <left|right>'"
        )
    return location


def opposite(location: str) -> str:
    """The opposite location, word by word ("bottom left" -> "top right")."""
    check_location(location)
    return " ".join(OPPOSITE[w] for w in location.split(" "))
