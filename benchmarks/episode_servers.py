"""Episodes per minute for a small torch policy: one load vs a load per episode, batched vs not.

The episode servers (harness/executors/episode_servers.py) keep the policy in the evaluating
process.
This script measures what that buys on the CPU, with a small convolutional heatmap policy
(random weights: acting costs the same trained or not) on the tiny cloth preset:

* `per-episode load`: the method is not batched, so every episode loads the checkpoint
  again and acts one observation at a time (what a plugin written before batching gets);
* `one load, unbatched`: batched, but `act_batch` loops over `act`;
* `one load, batched`: batched, one forward pass for every waiting episode.

    python benchmarks/episode_servers.py [--episodes 8] [--workers 2] [--width 64]

It prints one row per mode and the ratios to the per-episode mode. References are computed
(and cached) first, so the timed runs measure the method's episodes only.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.evaluation import EvalConfig, evaluate
from harness.methods.base import Method, Policy
from harness.methods.registry import register_method
from harness.types import Action, Observation


def _net(width: int):
    import torch

    return torch.nn.Sequential(
        torch.nn.Conv2d(5, width, 3, padding=1), torch.nn.ReLU(),
        torch.nn.Conv2d(width, width, 3, padding=1), torch.nn.ReLU(),
        torch.nn.Conv2d(width, width, 3, padding=1), torch.nn.ReLU(),
        torch.nn.Conv2d(width, 2, 1))


class HeatmapPolicy(Policy):
    """Pick and place at the argmax of two heatmaps over RGB-D + mask."""

    def __init__(self, directory: str, width: int, batched: bool) -> None:
        import torch

        self.net = _net(width)
        self.net.load_state_dict(torch.load(Path(directory) / "weights.pt", weights_only=True))
        self.net.eval()
        self.batched = batched

    def act(self, observation: Observation) -> Action:
        return self._forward([observation])[0]

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        if not self.batched:
            return [self.act(o) for o in observations]
        return self._forward(observations)

    def _forward(self, observations: list[Observation]) -> list[Action]:
        import torch

        x = torch.stack([torch.from_numpy(np.concatenate([
            o.rgb.astype(np.float32).transpose(2, 0, 1) / 255.0, o.depth[None],
            o.mask[None].astype(np.float32)])) for o in observations])
        with torch.no_grad():
            heat = self.net(x)
        actions = []
        w = heat.shape[-1]
        for h in heat:
            pick, place = (int(torch.argmax(h[c])) for c in range(2))
            actions.append(Action.single((pick % w + 0.5, pick // w + 0.5),
                                         (place % w + 0.5, place // w + 0.5)))
        return actions


class _Benchmarked(Method):
    description = "benchmark: a small conv heatmap policy"
    needs_training = False
    context_frames = 0
    width: ClassVar[int] = 64
    unbatched_forward: ClassVar[bool] = False

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        raise RuntimeError("load it from a checkpoint")

    def load(self, directory, seed: int = 0) -> Policy:
        return HeatmapPolicy(str(directory), self.width, batched=not self.unbatched_forward)


@register_method("bench_per_episode")
class PerEpisode(_Benchmarked):
    batched = False


@register_method("bench_one_load_unbatched")
class OneLoadUnbatched(_Benchmarked):
    batched = True
    unbatched_forward = True


@register_method("bench_one_load_batched")
class OneLoadBatched(_Benchmarked):
    batched = True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8, help="corner si episodes per mode")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--width", type=int, default=64, help="conv channels")
    parser.add_argument("--cache", type=Path, default=Path(".cache/fold-harness"))
    args = parser.parse_args()
    import torch

    _Benchmarked.width = args.width
    torch.manual_seed(0)
    with tempfile.TemporaryDirectory() as tmp:
        checkpoint = Path(tmp) / "ckpt"
        checkpoint.mkdir()
        torch.save(_net(args.width).state_dict(), checkpoint / "weights.pt")
        start = time.perf_counter()
        HeatmapPolicy(str(checkpoint), args.width, True)
        load_s = time.perf_counter() - start

        def run(method: str) -> tuple[float, dict]:
            config = EvalConfig(method=method, task="corner", out=Path(tmp) / method,
                                splits=("si",), episodes=args.episodes, sim_preset="tiny",
                                checkpoint=str(checkpoint), workers=args.workers,
                                cache_dir=args.cache, progress=False)
            begin = time.perf_counter()
            summary = evaluate(config)
            return time.perf_counter() - begin, summary["splits"]["si"]

        run("bench_one_load_batched")  # computes and caches the references first
        print(f"{args.episodes} corner si episodes (tiny preset), {args.workers} workers, "
              f"conv width {args.width}, one checkpoint load {1000 * load_s:.0f} ms")
        print("| mode | wall s | episodes / min | ratio to per-episode | success |")
        print("|---|---:|---:|---:|---:|")
        rows = []
        for label, method in (("per-episode load", "bench_per_episode"),
                              ("one load, unbatched", "bench_one_load_unbatched"),
                              ("one load, batched", "bench_one_load_batched")):
            if (Path(tmp) / method).exists():
                _clear(Path(tmp) / method)
            seconds, stats = run(method)
            rows.append((label, seconds, stats))
        base = rows[0][1]
        for label, seconds, stats in rows:
            print(f"| {label} | {seconds:.1f} | {60 * args.episodes / seconds:.1f} | "
                  f"{base / seconds:.2f} | {stats['success_rate']:.3f} |")
        same = all(stats == rows[0][2] for _, _, stats in rows)
        print(f"identical summaries in all three modes: {same}")


def _clear(path: Path) -> None:
    import shutil

    shutil.rmtree(path)


if __name__ == "__main__":
    main()
