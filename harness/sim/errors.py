"""Typed simulator errors, so callers can tell a diverged simulation from a bug."""

from __future__ import annotations


class SimulationError(RuntimeError):
    """Base class of everything the cloth simulator reports as a failed simulation."""


class SimulationDiverged(SimulationError):
    """The cloth state is no longer physical; `cause` names which check tripped.

    cause is one of "nan", "stretch", "workspace".
    """

    def __init__(self, cause: str, detail: str) -> None:
        super().__init__(f"simulation diverged ({cause}): {detail}")
        self.cause = cause
        self.detail = detail

    def __reduce__(self):  # pickle by (cause, detail), so it crosses process boundaries
        return (type(self), (self.cause, self.detail))


class EmptyGraspError(SimulationError):
    """A pick point grasped no vertex (only raised when the caller requires a grasp)."""
