"""Draw one oracle episode per bimanual task for docs/bimanual.md (docs/images/).

Per task, a strip: the cloth before each step with each acting arm's pick (disc) -> place
(arrowhead), left arm in blue and right arm in orange, the step's instruction beneath, and
the cloth after the last step. The episode is the oracle's rollout of the task's plan
(`harness.protocol.episodes.rollout`, in a fresh process as `harness eval` runs it), so the
strip shows the reference every method is scored against.

    python docs/bimanual_episodes.py                  # docs/images/bimanual-episode-<task>.png
    python docs/bimanual_episodes.py --preset tiny    # faster, coarser

Pillow only; deterministic for a given preset, split and seed.
"""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from harness.camera import Camera
from harness.protocol.episodes import RolloutResult, RolloutSpec, rollout
from harness.sim.isolation import run_isolated
from tasks import get_task, list_tasks

ARM_COLOURS = {"left": (30, 110, 255), "right": (255, 120, 0)}
CAPTION_LINES, LINE = 5, 12
#: The si seed drawn per task: one that shows the task's kinds of step (T-shirt seed 9: both
#: sleeves at once, a one-arm refinement, the hem up with both arms).
SEEDS = {"bimanual_tshirt": 9, "bimanual_trousers": 0, "bimanual_skirt": 0,
         "bimanual_top": 0, "bimanual_towel": 0}


PANEL = 200  # pixels per panel side, after cropping to the cloth
MARGIN = 10


def _crop_box(result: RolloutResult) -> tuple[int, int, int]:
    """A square (x0, y0, side) around the cloth in every frame and every arm's points."""
    frames = [s.frame for s in result.steps] + [result.final_frame]
    mask = np.logical_or.reduce([f.mask for f in frames])
    ys, xs = np.nonzero(mask)
    pts = [p for s in result.steps for a in s.arms for p in (a.pick_px, a.place_px)]
    xs = np.concatenate([xs, [p[0] for p in pts]])
    ys = np.concatenate([ys, [p[1] for p in pts]])
    h, w = mask.shape
    side = int(min(min(h, w), max(xs.max() - xs.min(), ys.max() - ys.min()) + 2 * MARGIN))
    cx, cy = (xs.max() + xs.min()) / 2, (ys.max() + ys.min()) / 2
    x0 = int(np.clip(cx - side / 2, 0, w - side))
    y0 = int(np.clip(cy - side / 2, 0, h - side))
    return x0, y0, side


def _panel(rgb: np.ndarray, caption: str, arrows: list[tuple[str, tuple, tuple]],
           box: tuple[int, int, int]) -> Image.Image:
    x0, y0, side = box
    scale = PANEL / side
    crop = Image.fromarray(rgb).crop((x0, y0, x0 + side, y0 + side))
    h = w = PANEL
    image = Image.new("RGB", (w, h + CAPTION_LINES * LINE + 4), (255, 255, 255))
    image.paste(crop.resize((PANEL, PANEL), Image.Resampling.BICUBIC), (0, 0))
    draw = ImageDraw.Draw(image)
    for arm, pick_px, place_px in arrows:
        pick = ((pick_px[0] - x0) * scale, (pick_px[1] - y0) * scale)
        place = ((place_px[0] - x0) * scale, (place_px[1] - y0) * scale)
        colour = ARM_COLOURS[arm]
        draw.line([pick, place], fill=colour, width=3)
        u, v = pick
        draw.ellipse([u - 4, v - 4, u + 4, v + 4], fill=colour, outline=(0, 0, 0))
        d = np.subtract(place, pick)
        n = float(np.hypot(*d)) or 1.0
        back, side = -d / n * 9, np.array([-d[1], d[0]]) / n * 5
        tip = np.asarray(place, float)
        draw.polygon([tuple(tip), tuple(tip + back + side), tuple(tip + back - side)],
                     fill=colour)
    for i, line in enumerate(textwrap.wrap(caption, width=w // 6)[:CAPTION_LINES]):
        draw.text((2, h + 2 + i * LINE), line, fill=(0, 0, 0))
    return image


def episode_strip(task: str, result: RolloutResult, instructions: list[str]) -> Image.Image:
    box = _crop_box(result)
    panels = []
    for number, (step, text) in enumerate(zip(result.steps, instructions, strict=True), 1):
        arrows = [(a.arm, a.pick_px, a.place_px) for a in step.arms]
        panels.append(_panel(step.frame.rgb, f"{number}. {text}", arrows, box))
    panels.append(_panel(result.final_frame.rgb, f"{task}: after step {len(result.steps)}",
                         [], box))
    width = sum(p.width for p in panels) + 4 * (len(panels) - 1)
    strip = Image.new("RGB", (width, max(p.height for p in panels)), (255, 255, 255))
    x = 0
    for p in panels:
        strip.paste(p, (x, 0))
        x += p.width + 4
    return strip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="default")
    parser.add_argument("--split", default="si")
    parser.add_argument("--size", type=int, default=320, help="camera image size")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "images")
    parser.add_argument("--task", action="append", choices=list_tasks(suite="bimanual"),
                        help="only this task (repeatable; default: every bimanual task)")
    args = parser.parse_args()
    for task in args.task or list_tasks(suite="bimanual"):
        plan = get_task(task).plan(args.split, SEEDS.get(task, 0))
        camera = Camera(width=args.size, height=args.size)
        result = run_isolated(rollout, RolloutSpec.oracle(plan, args.preset, camera, None))
        if not result.ok:
            raise SystemExit(f"{task}: the oracle's episode did not finish ({result.diverged})")
        path = args.out / f"bimanual-episode-{task.removeprefix('bimanual_')}.png"
        strip = episode_strip(task, result, [s.instruction for s in plan.steps])
        strip.quantize(colors=128).save(path, optimize=True)
        print(f"wrote {path} ({path.stat().st_size // 1024} kB)")


if __name__ == "__main__":
    main()
