"""The rollout GIFs of `harness report`: which episodes, rendered once, cached beside the page.

Each GIF is what `harness render --format gif --heatmaps` draws (harness/report/render_rollout.py)
for the first episode seed of a run, with the run's method, checkpoint, method config,
preset and camera size, so it shows an episode the run scored. Heatmaps are drawn where the
method's policy implements `Policy.last_heatmaps`, and left out (not refused) elsewhere.

Rendering runs the simulator (two rollouts per GIF), so it is cached: a GIF's file name
carries the digest of everything that decides its pixels (the episode, the physics, the
checkpoint's files, and the source of the two modules that run and draw it), and a file of
that name is reused. A learned run whose checkpoint is not on this machine, or does not
load, gets a note in its cell instead of a GIF; the page is made either way.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from harness.util.jsonvalues import parameters_digest
from harness.util.progress import progress_enabled

GIF_CHOICES = ("none", "first", "all")  # --gifs: none, the first split of each run, every split
SPLIT_ORDER = ("si", "usi", "ut")
GIF_DIR = "gifs"


def validate_gifs(choice: str) -> str:
    if choice not in GIF_CHOICES:
        raise ValueError(f"unknown --gifs {choice!r}; valid choices: {', '.join(GIF_CHOICES)}")
    return choice


@dataclass(frozen=True)
class GifJob:
    """One episode to draw, from one run's summary.json and run.json."""

    method: str
    task: str
    split: str
    seed: int
    sim_preset: str
    sim_config: dict
    size: int
    checkpoint: str | None
    method_config: dict = field(default_factory=dict)
    label: str = ""  # the run's row: the method, and what a learner was trained on


@dataclass(frozen=True)
class GifCell:
    method: str
    label: str
    task: str
    split: str
    path: str | None  # relative to the page; None: not drawn, `note` says why
    note: str


def run_label(summary: dict) -> str:
    """The row of a run, as `harness chart` labels it: two trainings of one method (on
    other numbers of demonstrations) are two rows, each with its own GIFs."""
    method = str(summary["method"])
    training = summary.get("training") or {}
    if summary.get("untrained"):
        return f"{method} (untrained)"
    if not summary.get("checkpoint"):
        return method
    demos = training.get("demos_per_task")
    return f"{method} ({demos} demos)" if demos is not None else f"{method} (checkpoint)"


def jobs_of_run(summary: dict, run: dict) -> list[GifJob]:
    """A job per scored split of the run, on its first episode seed."""
    seeds = summary.get("episode_seeds") or [summary.get("seed", 0)]
    camera = summary.get("camera") or {}
    return [GifJob(method=summary["method"], task=summary["task"], split=split,
                   seed=int(seeds[0]), sim_preset=str(summary.get("sim_preset", "default")),
                   sim_config=dict(summary.get("sim_config") or {}),
                   size=int(camera.get("width", 224)), checkpoint=summary.get("checkpoint"),
                   method_config=dict(run.get("method_config") or {}),
                   label=run_label(summary))
            for split in summary["splits"]]


def chosen_jobs(jobs: Iterable[GifJob], choice: str) -> list[GifJob]:
    """`all`: one per run label, task and split; `first`: one per run label and task, its
    first split in the paper's order; `none`: none. The first job given for a cell wins."""
    validate_gifs(choice)
    if choice == "none":
        return []
    order = {split: i for i, split in enumerate(SPLIT_ORDER)}
    ordered = sorted(jobs, key=lambda j: order.get(j.split, len(order)))
    picked: dict[tuple, GifJob] = {}
    for job in ordered:
        key = (job.label, job.task) if choice == "first" else (job.label, job.task, job.split)
        picked.setdefault(key, job)
    return list(picked.values())


def _files_stamp(path: Path) -> list:
    """(name, size, mtime) of a checkpoint's files: a retrained checkpoint draws anew."""
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    return [[str(p.relative_to(path)) if p != path else p.name, p.stat().st_size,
             p.stat().st_mtime_ns] for p in files]


def _code_stamp() -> str:
    """The source of the modules that run and draw an episode: a change there redraws."""
    from harness.report import pictures, render_rollout

    sources = [Path(m.__file__).read_bytes() for m in (render_rollout, pictures)]
    return hashlib.sha256(b"".join(sources)).hexdigest()


def _physics_now(job: GifJob) -> dict:
    """The preset's physics today, which the episode is drawn with."""
    from harness.sim.config import get_preset

    return get_preset(job.sim_preset).key()


def cache_name(job: GifJob) -> str:
    checkpoint = Path(job.checkpoint) if job.checkpoint else None
    drawn = {k: v for k, v in job.__dict__.items() if k != "label"}  # a row name draws nothing
    key = {"job": drawn, "code": _code_stamp(), "physics": _physics_now(job),
           "checkpoint_files": _files_stamp(checkpoint) if checkpoint else None}
    return f"{job.method}-{job.task}-{job.split}-seed{job.seed}-{parameters_digest(key)[:12]}"


def _checkpoint_problem(job: GifJob) -> str | None:
    if job.checkpoint and not Path(job.checkpoint).exists():
        return f"not drawn: the checkpoint {job.checkpoint} is not on this machine"
    return None


def _draw(job: GifJob, path: Path, cache_dir: Path) -> bool:
    """Render the episode to `path`; whether heatmaps were drawn."""
    from harness.methods.registry import get_method
    from harness.protocol.episodes import make_policy
    from harness.report import render_rollout

    policy = make_policy(get_method(job.method), job.checkpoint, job.method_config, job.seed)
    heatmaps = render_rollout.has_heatmap_hook(policy)
    rendered = render_rollout.render_episode(render_rollout.RenderRequest(
        task=job.task, split=job.split, seed=job.seed, out=path, method=job.method,
        checkpoint=job.checkpoint, method_config=job.method_config,
        sim_preset=job.sim_preset, size=job.size, cache_dir=cache_dir, fmt="gif",
        heatmaps=heatmaps))
    return heatmaps and any(s.heatmaps for s in rendered.picture.steps)


def _caption(job: GifJob, heatmaps: bool) -> str:
    """The seed, the heatmaps, and a warning when the preset's physics has changed since
    the run: the GIF then shows today's physics, not the episode that was scored."""
    parts = [f"seed {job.seed}", "heatmaps under each method step" if heatmaps
             else "no heatmaps (the method gives none)"]
    now, then = parameters_digest(_physics_now(job))[:8], parameters_digest(job.sim_config)[:8]
    if job.sim_config and now != then:
        parts.append(f"drawn with today's physics {now}; the run was scored on {then}")
    return "; ".join(parts)


def render_gifs(jobs: list[GifJob], out: Path, cache_dir: Path) -> list[GifCell]:
    """Draw (or reuse) every job's GIF under out/gifs/, with a progress bar; files there that
    no job names any more are removed, so the folder holds what the page shows."""
    from tqdm import tqdm

    folder = out / GIF_DIR
    folder.mkdir(parents=True, exist_ok=True)
    cells, kept = [], set()
    bar = tqdm(jobs, desc="report gifs", unit="gif", disable=not jobs or not progress_enabled())
    for job in bar:
        bar.set_postfix_str(f"{job.method} {job.task} {job.split}")
        problem = _checkpoint_problem(job)
        if problem is not None:
            cells.append(GifCell(job.method, job.label, job.task, job.split, None, problem))
            continue
        name = cache_name(job)
        gif, meta = folder / f"{name}.gif", folder / f"{name}.json"
        kept.update({gif.name, meta.name})
        stored = _stored(meta) if gif.is_file() else None
        if stored is None:
            try:
                heatmaps = _draw(job, gif, cache_dir)
            except Exception as err:  # a checkpoint that does not load, a plugin that raises
                gif.unlink(missing_ok=True)
                cells.append(GifCell(job.method, job.label, job.task, job.split, None,
                                     f"not drawn: {type(err).__name__}: {err}"))
                continue
            stored = {"caption": _caption(job, heatmaps)}
            meta.write_text(json.dumps(stored, sort_keys=True) + "\n", encoding="utf-8")
        cells.append(GifCell(job.method, job.label, job.task, job.split, f"{GIF_DIR}/{gif.name}",
                             str(stored["caption"])))
    bar.close()
    for stale in folder.iterdir():
        if stale.suffix in (".gif", ".json") and stale.name not in kept:
            stale.unlink()
    return cells


def _stored(meta: Path) -> dict | None:
    try:
        value = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return value if isinstance(value, dict) and "caption" in value else None
