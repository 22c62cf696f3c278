"""Drawing the pictures of one episode: panels, arrows, captions, a PNG strip or a GIF.

Pure drawing (PIL, no simulator): `harness.report.render_rollout` runs the episode and its oracle
reference and fills an `EpisodePicture`; this module only lays it out, so the layout can be
tested on synthetic frames in milliseconds.

Each step's panel is the frame the step acted on with two arrows, pick (disc) to place
(arrowhead): this episode's action in `ACTED_COLOUR` (the method's, or the oracle's on the
steps the oracle performs, as the caption says) over the oracle's action of the same step
in its reference episode in `REFERENCE_COLOUR`. The caption gives the step, who acted,
the error against the reference after the step and a tick (success) or cross. A step with
heatmaps (`Policy.last_heatmaps`) gets two more panels, pick and place maps overlaid.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

FORMATS = ("png", "gif")
ACTED_COLOUR = (255, 110, 0)  # this episode's pick -> place
REFERENCE_COLOUR = (0, 190, 255)  # the oracle's, in the reference episode
OUTLINE_COLOUR = (0, 0, 0)  # around every arrow and ring, inside a halo (`_draw_arrow`)
HALO_COLOUR = (255, 255, 255)
HEAT_COLOURS = {"pick": (255, 30, 30), "place": (30, 80, 255)}
TICK_COLOUR = (0, 150, 0)
CROSS_COLOUR = (210, 0, 0)
LINE_HEIGHT = 13
CAPTION_LINES = 4
CAPTION_HEIGHT = CAPTION_LINES * LINE_HEIGHT + 6
LEGEND_HEIGHT = 2 * LINE_HEIGHT + 6
GAP = 4  # pixels between panels
PICK_RADIUS = 4
GIF_FRAME_MS = 1500


@dataclass(frozen=True)
class Arrow:
    """A pick -> place in image pixels (u right, v down), as in `harness.types.Action`."""

    pick: tuple[float, float]
    place: tuple[float, float]


@dataclass(frozen=True)
class StepPicture:
    """What one step's panels show."""

    number: int  # 1-based, as captioned
    actor: str  # "method" or "oracle"
    instruction: str
    rgb: np.ndarray  # (H, W, 3) uint8: the frame the step acted on
    acted: Arrow | None  # None: the action was refused, never executed
    reference: Arrow | None  # None: the reference has no such step (it diverged)
    error_m: float | None  # mean vertex distance to the reference after the step
    success: bool | None  # None: not scored (the reference diverged)
    note: str | None = None  # e.g. why the action was refused
    heatmaps: dict[str, np.ndarray] | None = None  # {"pick": HxW, "place": HxW}
    # a bimanual step's second arm (docs/bimanual.md): drawn like `acted` / `reference`
    acted_second: Arrow | None = None
    reference_second: Arrow | None = None
    mask_iou: float | None = None  # shown instead of the error where success is by IoU


@dataclass(frozen=True)
class EpisodePicture:
    steps: list[StepPicture]
    final_rgb: np.ndarray | None  # the cloth after the last step (None: the episode stopped)
    final_caption: str


def _arrow_layer(draw: ImageDraw.ImageDraw, arrow: Arrow, colour: tuple[int, int, int],
                 grow: int) -> None:
    """The arrow's shape in one colour, `grow` pixels wider on every side."""
    (pu, pv), (qu, qv) = arrow.pick, arrow.place
    draw.line([(pu, pv), (qu, qv)], fill=colour, width=3 + 2 * grow)
    length = math.hypot(qu - pu, qv - pv)
    if length > 1e-6:
        du, dv = (qu - pu) / length, (qv - pv) / length
        size = min(9.0, max(4.0, length / 2))
        base = (qu - size * du, qv - size * dv)
        head = [(qu, qv), (base[0] - 0.6 * size * dv, base[1] + 0.6 * size * du),
                (base[0] + 0.6 * size * dv, base[1] - 0.6 * size * du)]
        draw.polygon(head, fill=colour)
        if grow:
            draw.line([*head, head[0]], fill=colour, width=2 * grow + 1, joint="curve")
    r = PICK_RADIUS + grow
    draw.ellipse([pu - r, pv - r, pu + r, pv + r], fill=colour)


def _draw_arrow(draw: ImageDraw.ImageDraw, arrow: Arrow, colour: tuple[int, int, int]) -> None:
    """The arrow in `colour`, outlined in black inside a white halo.

    The cloth's colours change with every episode (harness/sim/pybullet_render.py
    `cloth_texture`: any saturated hue and its light accent), so no one arrow colour
    stands out on all of them; a cyan arrow all but vanished on a cyan cloth. Over every
    colour the texture draws, one of the three bands has a contrast ratio of at least
    4.5 (tests/harness/test_pictures.py checks it)."""
    for band, grow in ((HALO_COLOUR, 2), (OUTLINE_COLOUR, 1), (colour, 0)):
        _arrow_layer(draw, arrow, band, grow)
    draw.point(arrow.pick, fill=colour)  # the pick pixel itself is the arrow's colour


def _draw_ring(draw: ImageDraw.ImageDraw, u: float, v: float, r: int,
               colour: tuple[int, int, int]) -> None:
    """A ring of `colour` with the arrows' black outline and white halo (`_draw_arrow`)."""
    for band, grow, width in ((HALO_COLOUR, 2, 6), (OUTLINE_COLOUR, 1, 4), (colour, 0, 2)):
        draw.ellipse([u - r - grow, v - r - grow, u + r + grow, v + r + grow], outline=band,
                     width=width)


def _draw_mark(draw: ImageDraw.ImageDraw, x: float, y: float, success: bool | None) -> None:
    """A tick or a cross (shapes, since the default font has no such glyphs)."""
    if success is None:
        return
    if success:
        draw.line([(x, y + 5), (x + 3, y + 9), (x + 10, y)], fill=TICK_COLOUR, width=2)
    else:
        draw.line([(x, y), (x + 9, y + 9)], fill=CROSS_COLOUR, width=2)
        draw.line([(x, y + 9), (x + 9, y)], fill=CROSS_COLOUR, width=2)


def _canvas(rgb: np.ndarray) -> tuple[Image.Image, ImageDraw.ImageDraw]:
    h, w = rgb.shape[:2]
    panel = Image.new("RGB", (w, h + CAPTION_HEIGHT), "white")
    panel.paste(Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8)), (0, 0))
    return panel, ImageDraw.Draw(panel)


def _caption(draw: ImageDraw.ImageDraw, top: int, width: int, first: str, rest: str,
             success: bool | None = None) -> None:
    draw.text((4, top + 2), first, fill="black")
    _draw_mark(draw, 4 + draw.textlength(first) + 5, top + 3, success)
    for i, line in enumerate(textwrap.wrap(rest, width=max(20, width // 6))[:CAPTION_LINES - 1]):
        draw.text((4, top + 2 + LINE_HEIGHT * (i + 1)), line, fill=(60, 60, 60))


def _status(step: StepPicture) -> str:
    if step.acted is None:
        return f"refused ({step.note})" if step.note else "refused"
    if step.error_m is None:
        return "not scored"
    if step.mask_iou is not None:
        return f"IoU {step.mask_iou:.2f}, error {1000 * step.error_m:.1f} mm"
    return f"error {1000 * step.error_m:.1f} mm"


def step_panel(step: StepPicture) -> Image.Image:
    """The frame with the reference's arrow, then this episode's on top, and the caption."""
    panel, draw = _canvas(step.rgb)
    for arrow in (step.reference, step.reference_second):
        if arrow is not None:
            _draw_arrow(draw, arrow, REFERENCE_COLOUR)
    for arrow in (step.acted, step.acted_second):
        if arrow is not None:
            _draw_arrow(draw, arrow, ACTED_COLOUR)
    _caption(draw, step.rgb.shape[0], step.rgb.shape[1],
             f"{step.number}. {step.actor}: {_status(step)}", step.instruction, step.success)
    return panel


def _normalised(heatmap: np.ndarray, height: int, width: int) -> np.ndarray:
    """The map in [0, 1] (min to max) at the frame's size; a flat map is all zero."""
    values = np.asarray(heatmap, dtype=np.float32)
    low, high = float(values.min()), float(values.max())
    scaled = (values - low) / (high - low) if high > low else np.zeros_like(values)
    image = Image.fromarray(np.ascontiguousarray(scaled, dtype=np.float32))  # mode "F"
    return np.asarray(image.resize((width, height), Image.BILINEAR), dtype=np.float32)


def heatmap_panel(step: StepPicture, which: str) -> Image.Image:
    """The frame under a translucent `which` ("pick" or "place") heatmap of the step."""
    assert step.heatmaps is not None
    h, w = step.rgb.shape[:2]
    alpha = 0.75 * _normalised(step.heatmaps[which], h, w)[..., None]
    colour = np.array(HEAT_COLOURS[which], dtype=np.float32)
    blended = step.rgb.astype(np.float32) * (1 - alpha) + colour * alpha
    panel, draw = _canvas(np.clip(blended, 0, 255).astype(np.uint8))
    if step.acted is not None:
        u, v = step.acted.pick if which == "pick" else step.acted.place
        _draw_ring(draw, u, v, PICK_RADIUS + 2, ACTED_COLOUR)
    _caption(draw, h, w, f"{step.number}. {which} heatmap",
             f"{step.actor}'s {which} (ring: its chosen pixel)")
    return panel


def _final_panel(picture: EpisodePicture, like: np.ndarray | None) -> Image.Image:
    if picture.final_rgb is not None:
        rgb = picture.final_rgb
    else:  # the episode stopped: a grey panel that says why
        shape = like.shape if like is not None else (224, 224, 3)
        rgb = np.full(shape, 200, dtype=np.uint8)
    panel, draw = _canvas(rgb)
    _caption(draw, rgb.shape[0], rgb.shape[1], "result", picture.final_caption)
    return panel


def episode_columns(picture: EpisodePicture) -> list[list[Image.Image]]:
    """Per step its panels (the step's, then its heatmaps), and a last column: the result."""
    columns = []
    for step in picture.steps:
        panels = [step_panel(step)]
        if step.heatmaps is not None:
            panels += [heatmap_panel(step, "pick"), heatmap_panel(step, "place")]
        columns.append(panels)
    like = picture.steps[-1].rgb if picture.steps else None
    columns.append([_final_panel(picture, like)])
    return columns


def _legend(width: int) -> Image.Image:
    band = Image.new("RGB", (width, LEGEND_HEIGHT), "white")
    draw = ImageDraw.Draw(band)
    for i, (colour, text) in enumerate([(ACTED_COLOUR, "this episode's pick -> place"),
                                         (REFERENCE_COLOUR, "oracle's, reference episode")]):
        y = 3 + i * LINE_HEIGHT
        draw.rectangle([4, y + 1, 14, y + 9], fill=colour, outline=OUTLINE_COLOUR)
        draw.text((19, y), text, fill="black")
    return band


def strip_image(picture: EpisodePicture) -> Image.Image:
    """The legend over one column per step (heatmaps under their step) and the result."""
    columns = episode_columns(picture)
    widths = [max(p.width for p in column) for column in columns]
    heights = [sum(p.height for p in column) + GAP * (len(column) - 1) for column in columns]
    width = sum(widths) + GAP * (len(columns) - 1)
    strip = Image.new("RGB", (width, LEGEND_HEIGHT + max(heights)), "white")
    strip.paste(_legend(width), (0, 0))
    x = 0
    for column, column_width in zip(columns, widths, strict=True):
        y = LEGEND_HEIGHT
        for panel in column:
            strip.paste(panel, (x, y))
            y += panel.height + GAP
        x += column_width + GAP
    return strip


def gif_frames(picture: EpisodePicture) -> list[Image.Image]:
    """One frame per step (its panels side by side) and one of the result, all one size."""
    rows = []
    for column in episode_columns(picture):
        width = sum(p.width for p in column) + GAP * (len(column) - 1)
        row = Image.new("RGB", (width, max(p.height for p in column)), "white")
        x = 0
        for panel in column:
            row.paste(panel, (x, 0))
            x += panel.width + GAP
        rows.append(row)
    width, height = max(r.width for r in rows), max(r.height for r in rows)
    frames = []
    for row in rows:
        frame = Image.new("RGB", (width, LEGEND_HEIGHT + height), "white")
        frame.paste(_legend(width), (0, 0))
        frame.paste(row, (0, LEGEND_HEIGHT))
        frames.append(frame)
    return frames


def validate_format(fmt: str) -> str:
    if fmt not in FORMATS:
        raise ValueError(f"unknown picture format {fmt!r}; valid formats: {', '.join(FORMATS)}")
    return fmt


def format_of(path: Path, fmt: str | None) -> str:
    """The format the file name ends in, which `fmt` (when given) must agree with: a PNG
    written as x.txt, or a GIF as x.png, would be opened as what its name says."""
    suffix = path.suffix.lower()
    named = suffix[1:] if suffix[1:] in FORMATS else None
    if fmt is not None:
        validate_format(fmt)
    if named is None:
        raise ValueError(f"--out {path}: unknown picture suffix {suffix or '(none)'!r}; "
                         f"valid suffixes: {', '.join('.' + f for f in FORMATS)}")
    if fmt is not None and fmt != named:
        raise ValueError(f"--out {path} ends in {suffix} but --format is {fmt}; name it "
                         f"{path.with_suffix('.' + fmt).name} or drop --format")
    return named


def save_picture(picture: EpisodePicture, path: str | Path, fmt: str = "png") -> Path:
    """Write the strip (png) or the animation (gif, looping) to `path`."""
    validate_format(fmt)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "png":
        strip_image(picture).save(path, format="PNG", optimize=True)
    else:
        first, *rest = gif_frames(picture)
        first.save(path, format="GIF", save_all=True, append_images=rest,
                   duration=GIF_FRAME_MS, loop=0, optimize=True)
    return path
