"""Pictures of rollouts: one panel per step (the frame the step acted on, with its pick
and place drawn), then the final cloth; the instruction under each panel."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from harness.episodes import RolloutResult

PANEL_TEXT_HEIGHT = 46


def _panel(rgb: np.ndarray, caption: str, pick=None, place=None) -> Image.Image:
    h, w = rgb.shape[:2]
    panel = Image.new("RGB", (w, h + PANEL_TEXT_HEIGHT), "white")
    panel.paste(Image.fromarray(rgb), (0, 0))
    draw = ImageDraw.Draw(panel)
    if pick is not None and place is not None:
        draw.line([tuple(pick), tuple(place)], fill=(255, 220, 0), width=2)
        r = 4
        draw.ellipse([pick[0] - r, pick[1] - r, pick[0] + r, pick[1] + r], outline=(255, 0, 0),
                     width=2)
        draw.rectangle([place[0] - r, place[1] - r, place[0] + r, place[1] + r],
                       outline=(0, 90, 255), width=2)
    lines = textwrap.wrap(caption, width=max(20, w // 6))[:3]
    for i, line in enumerate(lines):
        draw.text((4, h + 2 + 14 * i), line, fill="black")
    return panel


def rollout_strip(result: RolloutResult) -> Image.Image:
    """A horizontal strip of panels; needs a rollout run with `keep_frames=True`."""
    panels = []
    for step in result.steps:
        if step.frame is None:
            raise ValueError("the rollout kept no frames; run it with keep_frames=True")
        caption = f"{step.index + 1}. [{step.actor}] {step.instruction}"
        panels.append(_panel(step.frame.rgb, caption, step.pick_px, step.place_px))
    if result.final_frame is not None:
        panels.append(_panel(result.final_frame.rgb, "result"))
    width = sum(p.width for p in panels) + 4 * (len(panels) - 1)
    strip = Image.new("RGB", (width, max(p.height for p in panels)), "white")
    x = 0
    for p in panels:
        strip.paste(p, (x, 0))
        x += p.width + 4
    return strip


def save_rollout_picture(result: RolloutResult, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rollout_strip(result).save(path)
    return path
