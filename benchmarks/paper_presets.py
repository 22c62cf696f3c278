"""Each learned method's `paper` model at full size, with no GPU and no download: its
parameters, one training step and one act(), with peak memory and seconds.

    PYTHONPATH=. python benchmarks/paper_presets.py                  # all four, CPU, batch 1
    PYTHONPATH=. python benchmarks/paper_presets.py --methods bifold --batch 4
    PYTHONPATH=. python benchmarks/paper_presets.py --device cuda    # the paper's batch sizes
    PYTHONPATH=. python benchmarks/paper_presets.py --device cuda --hub   # the real weights

The model is the method's `offline_paper()` (baselines/<method>/config.py): the `paper`
preset with every tower that `paper` loads from the Hugging Face hub built from that
architecture's config with random weights instead, so it computes at the same size and
cost (`--hub` loads the real towers, for a machine with the weights or network). Each
method runs in a process of its own, so that its peak memory is its own: the process's
peak resident set on the CPU (`ru_maxrss`), `torch.cuda.max_memory_allocated` on a GPU.

The step is one optimiser step (AdamW, the preset's lr) on a batch of real training
samples: demonstrations the harness generates (one per task, tiny physics, 224 px frames:
the pixels' content does not change a step's cost), in the method's own sample view, as
the shared trainer feeds it (baselines/common/learned.py `datasets`). On the CPU the
default batch is 1; "peak at paper batch" then scales the step's growth in memory (the
activations, which grow with the batch) by the paper's batch size and adds the rest,
an estimate, marked "~". On CUDA the default batch is the paper's and the peak is measured.
act() is one observation of the same dataset, as evaluation gives it.
"""

from __future__ import annotations

import argparse
import importlib
import json
import resource
import subprocess
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

METHODS = ("bifold", "deng", "cliport", "foldsformer")
CACHE = Path(".cache/fold-harness")


def demo_dataset(cache: Path) -> Path:
    """One tiny-physics demonstration per task (cached: made once, reused after)."""
    from harness.demos import DemoConfig, generate_demos

    return generate_demos(DemoConfig(task="all", episodes=1, seed=0, sim_preset="tiny",
                                     cache_dir=cache, workers=1, progress=False))


def peak_bytes(device: str) -> int:
    import torch

    if device == "cuda":
        return int(torch.cuda.max_memory_allocated())
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB


def measure(name: str, device: str, batch: int | None, hub: bool, dataset_dir: Path) -> dict:
    """One method's figures (run in a process of its own)."""
    import torch

    from baselines.common.data import DemoTorchDataset
    from baselines.common.trainer import seed_everything, to_device
    from harness.data import DemoDataset
    from harness.methods.registry import get_method

    torch.set_num_threads(max(torch.get_num_threads(), 1))
    method = get_method(name)
    config = (method.presets["paper"] if hub
              else importlib.import_module(f"baselines.{name}.config").offline_paper())
    paper_batch = int(config.batch_size)
    batch = batch or (paper_batch if device == "cuda" else 1)
    config = replace(config, batch_size=batch, num_workers=0)
    typed = method.typed(asdict(config))
    frames = method.context_frames
    start = time.perf_counter()
    model = method.new_model(typed, frames, seed=0).to(device)
    build_s = time.perf_counter() - start
    total = sum(p.numel() for p in model.parameters())
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    train, _ = method.datasets(DemoDataset(dataset_dir), typed, seed=0)
    loader = torch.utils.data.DataLoader(train, batch_size=batch, shuffle=False)
    samples = to_device(next(iter(loader)), torch.device(device))
    if device == "cuda":
        torch.cuda.reset_peak_memory_stats()
    built = peak_bytes(device)  # the model and the batch, before the step
    loss_fn = method.parts().loss(typed)
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad],
                                  lr=typed.lr, weight_decay=typed.weight_decay)
    seed_everything(0)
    model.train()
    start = time.perf_counter()
    loss = loss_fn(model, samples)
    loss.backward()
    optimizer.step()
    if device == "cuda":
        torch.cuda.synchronize()
    step_s = time.perf_counter() - start
    stepped = peak_bytes(device)
    scaled = built + (stepped - built) * paper_batch / batch

    policy = method._policy(model.eval(), typed, frames)
    observation = DemoTorchDataset(DemoDataset(dataset_dir), frames,
                                   with_subgoals=method.subgoal_frames,
                                   val_fraction=0.0).observation(1)  # a step with context
    policy.act_batch([observation])  # warm-up: fills the text cache, as evaluation's first
    start = time.perf_counter()
    policy.act_batch([observation])
    if device == "cuda":
        torch.cuda.synchronize()
    act_s = time.perf_counter() - start
    return {"method": name, "device": device, "parameters": total, "trainable": trainable,
            "build_s": build_s, "batch": batch, "paper_batch": paper_batch,
            "loss": float(loss.detach()), "step_s": step_s, "peak_step_bytes": stepped,
            "peak_paper_batch_bytes": stepped if batch == paper_batch else scaled,
            "scaled": batch != paper_batch, "act_s": act_s,
            "peak_act_bytes": peak_bytes(device)}


def gib(n: float) -> str:
    return f"{n / 2**30:.2f} GiB"


def table(rows: list[dict]) -> str:
    head = ("| method | parameters | trainable | batch | step s | peak (step) | "
            "peak at paper batch | act() s |")
    lines = [head, "|" + "---|" * 8]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['method']} | error: {r['error']} |" + " |" * 6)
            continue
        approx = "~" if r["scaled"] else ""
        lines.append(
            f"| {r['method']} | {r['parameters'] / 1e6:.1f} M | {r['trainable'] / 1e6:.2f} M "
            f"| {r['batch']} | {r['step_s']:.2f} | {gib(r['peak_step_bytes'])} | "
            f"{approx}{gib(r['peak_paper_batch_bytes'])} (batch {r['paper_batch']}) | "
            f"{r['act_s']:.2f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--methods", default=",".join(METHODS),
                        help=f"comma-separated, of {', '.join(METHODS)}")
    parser.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    parser.add_argument("--batch", type=int, default=None,
                        help="training batch (default: 1 on the CPU, the paper's on CUDA)")
    parser.add_argument("--hub", action="store_true",
                        help="the real pretrained towers (needs them cached or network)")
    parser.add_argument("--cache", type=Path, default=CACHE)
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)  # the child's method
    parser.add_argument("--dataset", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one, args.device, args.batch, args.hub, args.dataset)))
        return
    methods = [m for m in args.methods.split(",") if m]
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        parser.error(f"unknown method {unknown[0]!r}; valid: {', '.join(METHODS)}")
    if args.batch is not None and args.batch < 1:
        parser.error(f"--batch must be at least 1 (got {args.batch})")
    dataset = demo_dataset(args.cache)
    rows = []
    for name in methods:
        command = [sys.executable, __file__, "--one", name, "--device", args.device,
                   "--dataset", str(dataset), *(["--hub"] if args.hub else []),
                   *(["--batch", str(args.batch)] if args.batch else [])]
        print(f"{name}: building the paper model ...", file=sys.stderr, flush=True)
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode:
            last = (done.stderr.strip().splitlines() or ["exit status " + str(done.returncode)])
            rows.append({"method": name, "error": last[-1][:200]})
        else:
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    if any("error" in r for r in rows):
        sys.exit(1)


if __name__ == "__main__":
    main()
