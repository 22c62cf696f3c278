"""Pictures: rollout strips and GIFs (arrows, panels, frames), the heatmap hook, charts."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from harness.cli import main
from harness.report.charts import bar_chart, chart_cells
from harness.report.pictures import (
    ACTED_COLOUR,
    CAPTION_HEIGHT,
    GAP,
    LEGEND_HEIGHT,
    REFERENCE_COLOUR,
    Arrow,
    EpisodePicture,
    StepPicture,
    episode_columns,
    format_of,
    save_picture,
    step_panel,
    strip_image,
)
from harness.report.render_rollout import RenderRequest, checked_heatmaps, render_episode
from tasks import get_task

REPO = Path(__file__).resolve().parents[2]
SIZE = 64


def _step(number: int, heatmaps: bool = False) -> StepPicture:
    rgb = np.full((SIZE, SIZE, 3), 128, np.uint8)
    maps = {"pick": np.eye(16), "place": np.ones((16, 16))} if heatmaps else None
    return StepPicture(number=number, actor="method", instruction="fold it in half",
                       rgb=rgb, acted=Arrow((10.0, 12.0), (40.0, 12.0)),
                       reference=Arrow((20.0, 50.0), (50.0, 50.0)), error_m=0.02,
                       success=False, heatmaps=maps)


def _picture(heatmaps: bool = False) -> EpisodePicture:
    return EpisodePicture(steps=[_step(1, heatmaps), _step(2)],
                          final_rgb=np.zeros((SIZE, SIZE, 3), np.uint8),
                          final_caption="0 of 2 steps succeeded")


def _near(pixel, colour, tolerance: int = 0) -> bool:
    return all(abs(int(a) - int(b)) <= tolerance for a, b in zip(pixel, colour, strict=True))


def test_strip_has_a_panel_per_step_and_the_arrow_colours_at_the_picks():
    picture = _picture()
    assert [len(column) for column in episode_columns(picture)] == [1, 1, 1]
    strip = strip_image(picture)
    assert strip.size == (3 * SIZE + 2 * GAP, LEGEND_HEIGHT + SIZE + CAPTION_HEIGHT)
    for column in range(2):
        x = column * (SIZE + GAP)
        assert strip.getpixel((x + 10, LEGEND_HEIGHT + 12)) == ACTED_COLOUR
        assert strip.getpixel((x + 20, LEGEND_HEIGHT + 50)) == REFERENCE_COLOUR


def _luminance(rgb: np.ndarray) -> np.ndarray:
    """WCAG relative luminance of (..., 3) uint8 colours."""
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    c = np.where(c <= 0.03928, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return c @ np.array([0.2126, 0.7152, 0.0722])


def _cloth_colours() -> np.ndarray:
    """Every colour the simulator's cloth textures draw, over many episode seeds."""
    from harness.sim.pybullet_render import cloth_texture

    return np.unique(np.concatenate([cloth_texture(seed, 32).reshape(-1, 3)
                                     for seed in range(100)]), axis=0)


def test_arrows_stand_out_on_every_cloth_colour():
    """Across each arrow, on a frame of any colour a cloth can have (the reference colour's
    own cyan among them), some band has a contrast ratio of at least 4.5 with it."""
    colours = _cloth_colours()
    assert len(colours) > 300
    worst = {}
    for colour in colours:
        rgb = np.broadcast_to(colour, (SIZE, SIZE, 3)).astype(np.uint8)
        background = _luminance(colour)
        for which in ("acted", "reference"):
            arrow = Arrow((10.0, 30.0), (50.0, 30.0))
            step = replace(_step(1), rgb=rgb, acted=arrow if which == "acted" else None,
                           reference=arrow if which == "reference" else None)
            across = np.asarray(step_panel(step))[22:39, 30]  # through the shaft
            lum = _luminance(across)
            ratio = (np.maximum(lum, background) + 0.05) / (np.minimum(lum, background) + 0.05)
            worst[which] = min(worst.get(which, np.inf), float(ratio.max()))
    assert worst["acted"] >= 4.5 and worst["reference"] >= 4.5, worst


def test_heatmaps_add_two_panels_under_their_step():
    picture = _picture(heatmaps=True)
    assert [len(column) for column in episode_columns(picture)] == [3, 1, 1]
    strip = strip_image(picture)
    panel = SIZE + CAPTION_HEIGHT
    assert strip.height == LEGEND_HEIGHT + 3 * panel + 2 * GAP
    # the pick map (an identity) tints the diagonal red, and not the corner off it
    y = LEGEND_HEIGHT + panel + GAP
    diagonal, off = strip.getpixel((30, y + 30)), strip.getpixel((60, y + 2))
    assert diagonal[0] > diagonal[2] + 80 and off == (128, 128, 128)


def test_gif_has_a_frame_per_step_and_the_result(tmp_path):
    path = save_picture(_picture(), tmp_path / "episode.gif", "gif")
    with Image.open(path) as gif:
        assert gif.n_frames == 3
        gif.seek(1)
        frame = gif.convert("RGB")
    assert _near(frame.getpixel((10, LEGEND_HEIGHT + 12)), ACTED_COLOUR, 40)
    assert _near(frame.getpixel((20, LEGEND_HEIGHT + 50)), REFERENCE_COLOUR, 40)


def test_rendered_oracle_gif_shows_each_step_scored_against_its_reference(tmp_path,
                                                                           shared_cache):
    plan = get_task("half").plan("si", 0)
    rendered = render_episode(RenderRequest(
        task="half", split="si", seed=0, out=tmp_path / "oracle.gif", method="oracle",
        sim_preset="tiny", cache_dir=shared_cache, fmt="gif"))
    assert rendered.result.ok
    steps = rendered.picture.steps
    assert len(steps) == len(plan.steps)
    # the oracle's episode is its own reference: no error, every step a success
    assert [(s.error_m, s.success) for s in steps] == [(0.0, True)] * len(steps)
    assert all(s.acted == s.reference for s in steps)
    with Image.open(rendered.path) as gif:
        assert gif.n_frames == len(plan.steps) + 1
        gif.seek(0)
        frame = gif.convert("RGB")
    u, v = steps[0].acted.pick
    assert _near(frame.getpixel((int(u), LEGEND_HEIGHT + int(v))), ACTED_COLOUR, 40)


def test_heatmaps_without_the_hook_are_one_line_naming_the_method(tmp_path, capsys):
    assert main(["render", "--method", "random", "--task", "half", "--preset", "tiny",
                 "--heatmaps", "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'random'" in err and "last_heatmaps" in err
    assert not (tmp_path / "x.png").exists()


def test_a_bad_picture_format_is_one_line(tmp_path, capsys):
    assert main(["render", "--task", "half", "--format", "bmp",
                 "--out", str(tmp_path / "x.bmp")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'bmp'" in err and "gif" in err


@pytest.mark.parametrize(("argv", "name", "says"), [
    ([], "x.txt", "unknown picture suffix '.txt'; valid suffixes: .png, .gif"),
    ([], "x", "unknown picture suffix '(none)'; valid suffixes: .png, .gif"),
    (["--format", "png"], "x.txt", "unknown picture suffix '.txt'"),
    (["--format", "gif"], "x.png", "ends in .png but --format is gif; name it x.gif"),
])
def test_an_out_suffix_that_is_no_picture_format_is_one_line(argv, name, says, tmp_path,
                                                             capsys):
    out = tmp_path / name
    assert main(["render", "--task", "half", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err and str(out) in err
    assert not out.exists()  # refused before any simulation


def test_the_out_suffix_names_the_format():
    assert format_of(Path("a.PNG"), None) == "png"
    assert format_of(Path("dir.v2/a.gif"), "gif") == "gif"


@pytest.mark.parametrize("value", [{"pick": np.zeros((4, 4))}, {"pick": np.zeros(4),
                                   "place": np.zeros(4)}, [1, 2]])
def test_bad_heatmaps_are_refused_naming_the_method(value):
    with pytest.raises(ValueError, match="'m'") as err:
        checked_heatmaps("m", value)
    assert "\n" not in str(err.value)


@pytest.mark.slow
def test_a_policy_with_the_hook_gets_heatmap_overlays(tmp_path, shared_cache, plugin_env):
    out = tmp_path / "heat.png"
    done = subprocess.run(
        [sys.executable, "-m", "harness.cli", "render", "--method", "tiny_heatmap", "--task",
         "half", "--split", "si", "--preset", "tiny", "--cache", str(shared_cache),
         "--heatmaps", "--out", str(out)], capture_output=True, text=True, env=plugin_env)
    assert done.returncode == 0, done.stderr
    assert "warning" not in done.stderr  # every step gave its maps
    with Image.open(out) as image:  # every step of the half fold is the method's in si
        assert image.height == LEGEND_HEIGHT + 3 * (224 + CAPTION_HEIGHT) + 2 * GAP


def _summary(root: Path, method: str, task: str, rates: dict[str, float | None],
             extra: dict | None = None, diverged: int = 0) -> None:
    run = root / f"{method}-{task}"
    run.mkdir(parents=True)
    splits = {split: {"success_rate": rate, "steps": 0 if rate is None else 10, "episodes": 2,
                      "scored_episodes": 2, "diverged_episodes": diverged}
              for split, rate in rates.items()}
    (run / "summary.json").write_text(json.dumps({
        "method": method, "task": task, "splits": splits, "episode_seeds": [0, 1],
        "sim_preset": "tiny", "training": None, **(extra or {})}))


def _bars(figure) -> int:
    from matplotlib.container import BarContainer

    return sum(len(c.patches) for ax in figure.axes for c in ax.containers
               if isinstance(c, BarContainer))


def test_chart_has_a_bar_per_run_and_task_and_skips_missing_cells(tmp_path):
    for task in ("half", "corner"):
        _summary(tmp_path, "oracle", task, {"si": 1.0, "ut": 0.9})
    _summary(tmp_path, "random", "half", {"si": 0.2, "ut": None})  # no corner run at all
    cells = chart_cells([tmp_path], "success_rate", "wilson")
    figure = bar_chart(cells, "success_rate", "wilson")
    assert _bars(figure) == 4 + 1  # random's corner and its empty ut are gaps, not zeros
    heights = [p.get_height() for ax in figure.axes for p in ax.patches]
    assert sorted(heights) == pytest.approx([20.0, 90.0, 90.0, 100.0, 100.0])
    out = tmp_path / "chart.png"
    assert main(["chart", str(tmp_path), "--ci", "wilson", "--out", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_chart_groups_sit_centred_on_their_task_ticks(tmp_path):
    """The quickstart's runs: the oracle on every task, the floors on half only. Each
    group's bars are centred on its tick, and no tick sits at a panel's edge."""
    for task in ("corner", "triangle", "half", "tshirt", "trousers"):
        _summary(tmp_path, "oracle", task, {"si": 1.0, "ut": 1.0})
    for method in ("noop", "random"):
        _summary(tmp_path, method, "half", {"si": 0.0 if method == "noop" else 0.2})
    figure = bar_chart(chart_cells([tmp_path], "success_rate", "wilson"), "success_rate",
                       "wilson")
    for ax in figure.axes:
        ticks = {label.get_text(): position for label, position
                 in zip(ax.get_xticklabels(), ax.get_xticks(), strict=True)}
        groups: dict[int, list[float]] = {}
        for patch in ax.patches:
            centre = patch.get_x() + patch.get_width() / 2
            groups.setdefault(round(centre), []).append(centre)
        assert groups  # both panels have bars
        for position, centres in groups.items():
            assert np.mean(centres) == pytest.approx(position)  # on its tick
        low, high = ax.get_xlim()
        assert min(ticks.values()) - low == pytest.approx(0.5)
        assert high - max(ticks.values()) == pytest.approx(0.5)
    si = figure.axes[0]
    assert len(si.patches) == 5 + 2 and sorted(
        round(p.get_x() + p.get_width() / 2) for p in si.patches).count(2) == 3  # half


def test_chart_marks_what_the_table_marks(tmp_path):
    """A split with a diverged episode has a hatched bar; an untrained run says so."""
    _summary(tmp_path, "deng", "half", {"si": 0.5}, diverged=1,
             extra={"checkpoint": "ckpt", "training": {"demos_per_task": 100}})
    _summary(tmp_path, "bifold", "half", {"si": 0.9}, extra={"untrained": True})
    _summary(tmp_path, "oracle", "half", {"si": 1.0})
    figure = bar_chart(chart_cells([tmp_path], "success_rate", "wilson"), "success_rate",
                       "wilson")
    hatches = {p.get_height(): p.get_hatch() for ax in figure.axes for p in ax.patches}
    assert hatches == pytest.approx({50.0: "//", 90.0: None, 100.0: None})
    assert [t.get_text() for t in figure.legends[0].texts] == [
        "oracle", "bifold (untrained)", "deng (100 demos)"]
    assert any("Hatched: episodes of the split ended in a method error or diverged"
               in t.get_text().replace("\n", " ") for t in figure.texts)


def test_chart_of_the_committed_runs_has_every_bar():
    cells = chart_cells([REPO / "results" / "runs"], "success_rate", "bootstrap")
    measured = {(c.method, c.task, c.split) for c in cells if c.value is not None}
    # one bar per measured cell; a task a run has not reached yet is a gap
    assert _bars(bar_chart(cells, "success_rate", "bootstrap")) == len(measured) > 0


@pytest.mark.parametrize(("option", "bad", "valid"), [("--ci", "normal", "wilson"),
                                                       ("--rate", "speed", "success_rate")])
def test_chart_bad_options_are_one_line(option, bad, valid, tmp_path, capsys):
    assert main(["chart", str(REPO / "results" / "runs"), option, bad,
                 "--out", str(tmp_path / "c.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and repr(bad) in err and valid in err
