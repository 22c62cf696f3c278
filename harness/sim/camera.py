"""The camera moved to `harness.camera` (a light module learners can import without the
simulator); this name stays so existing imports keep working."""

from harness.camera import Camera

__all__ = ["Camera"]
