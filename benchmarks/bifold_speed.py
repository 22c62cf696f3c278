"""BiFold's cost: act() latency and training samples per second, per preset.

    python benchmarks/bifold_speed.py                        # tiny and small, on the CPU
    python benchmarks/bifold_speed.py --preset small --steps 10
    python benchmarks/bifold_speed.py --preset paper --device cuda   # the GPU check
    python benchmarks/bifold_speed.py --method deng --preset small   # Deng et al.'s model

Batches are synthetic (random images, real instructions): a step's cost does not depend on
the pixels, and no demonstrations are needed. Context slots are filled as a training set
fills them: a sample at episode step k has min(k, H) keyframes, and the benchmark cycles k
over 0..3 (mean 1.5 filled slots, about what the five tasks give), besides timing the
no-context variant. The `paper` preset wants SigLIP base weights from the Hugging Face hub;
where they cannot be downloaded (`--scratch`, or automatically when loading fails) the same
architecture is built from SigLIP base's config with random weights, which costs the same.

The training-time estimate multiplies by the samples of `harness run --task all --demos
100` (--samples, default 1,600) and the preset's epochs, plus the validation passes.

`--method deng` times Deng et al.'s model the same way (`deng_main`): synthetic cloth
depth images (a raised rectangle of random size and place) give its graph, and the
per-sample data work done in the training process (the shared augmentation of the frame,
the graph's sampling) is counted too.

`--method foldsformer` times Foldsformer (`foldsformer_main`) on synthetic cloth frames
with 2, 3 or 4 subgoals per sample in turn (the five tasks' episodes have 2 to 4 steps),
counting its per-sample data work too (the shared augmentation of the frame and its
subgoals, the frame stack of baselines/foldsformer/inputs.py).

`--method cliport` times CLIPort (`cliport_main`) on synthetic cloth frames, counting its
per-sample data work too (the shared augmentation of RGB, depth and mask, and the input
function of baselines/cliport/inputs.py); act() is the attention, then the transport
around its pick. `paper` wants CLIP ViT-B/16 from the hub; `--scratch` (or a failed
download) builds CLIP ViT-B/16's architecture and CLIP's base text tower from configs.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import torch

from baselines.bifold.config import MINILM, PRESETS, BiFoldConfig
from baselines.bifold.method import BiFoldMethod
from baselines.bifold.model import count_parameters
from baselines.common.learned import LearnedMethod
from baselines.common.policy import LearnedPolicy
from harness.camera import Camera
from harness.methods.base import Policy
from harness.types import Keyframe, Observation

INSTRUCTIONS = ["Fold the top left corner to the centre.", "Fold the cloth in half, left to "
                "right.", "Bring the right sleeve onto the body.", "Fold the left leg over."]


BIFOLD = BiFoldMethod()
# Deng's and CLIPort's `paper` presets compute the official networks, whose inputs the
# synthetic batches here do not build (a one-channel masked depth, CLIPort's six-channel
# RGB-D); their training samples come from the method itself there
PAPER_ELSEWHERE = ("{method} paper: the official architecture; time it with "
                   "`python benchmarks/paper_presets.py --methods {method}` (real samples, "
                   "offline_paper())")


def build_model(config: BiFoldConfig, context: int, seed: int) -> torch.nn.Module:
    """BiFold's network as training builds it (baselines/common/learned.py `new_model`)."""
    return BIFOLD.new_model(config, context, seed)


def untrained_policy(method: LearnedMethod, model: torch.nn.Module, config) -> Policy:
    """The policy evaluation acts with, around `model` (no checkpoint config)."""
    return LearnedPolicy(method.parts(), model, config, {})


def scratch(config: BiFoldConfig) -> BiFoldConfig:
    """The preset with its SigLIP towers built from configs (no download). The paper's
    text tower becomes a random SigLIP base text tower with the bundled MiniLM's
    tokenizer (its ids fit SigLIP's 32,000-token vocabulary)."""
    changes: dict = {}
    if config.vision_model:
        changes["vision_model"] = ""
    if config.text_model and config.text_model != MINILM:
        changes.update(text_model="", text_tokenizer=MINILM)
    return replace(config, **changes)


def batch(size: int, context: int, image: int, rng: np.random.Generator) -> dict:
    filled = [min(i % 4, context) for i in range(size)]
    valid = torch.tensor([[s >= context - f for s in range(context)] for f in filled],
                         dtype=torch.bool).reshape(size, context)
    pick = rng.uniform(40, image - 40, size=(size, 2, 2)).astype(np.float32)
    return {"rgb": torch.from_numpy(rng.integers(0, 255, (size, 3, image, image), np.uint8)),
            "context_rgb": torch.from_numpy(
                rng.integers(0, 255, (size, context, 3, image, image), np.uint8)),
            "context_valid": valid,
            "instruction": [INSTRUCTIONS[i % len(INSTRUCTIONS)] for i in range(size)],
            "pick_px": torch.from_numpy(pick), "place_px": torch.from_numpy(pick[:, ::-1].copy())}


def observation(context: int, image: int, rng: np.random.Generator) -> Observation:
    rgb = rng.integers(0, 255, (image, image, 3), np.uint8)
    mask = np.zeros((image, image), bool)
    mask[image // 4: 3 * image // 4, image // 4: 3 * image // 4] = True
    depth = np.ones((image, image), np.float32)
    frames = tuple(Keyframe(rgb, depth, mask, INSTRUCTIONS[0]) for _ in range(context))
    return Observation(rgb=rgb, depth=depth, mask=mask, camera=Camera(),
                       instruction=INSTRUCTIONS[0], task="corner", step_index=context,
                       context=frames)


def time_training(config: BiFoldConfig, context: int, device: torch.device, steps: int,
                  image: int) -> float:
    """Seconds per training sample (forward, backward, Adam step), after one warm-up."""
    model = build_model(config, context, 0).to(device).train()
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=0.0)
    loss_fn = BIFOLD.parts().loss(config)
    rng = np.random.default_rng(0)
    batches = [batch(config.batch_size, context, image, rng) for _ in range(min(steps, 4))]
    return train_seconds(model, optimizer, loss_fn, batches, steps, device) / (
        steps * config.batch_size)


def train_seconds(model: torch.nn.Module, optimizer: torch.optim.Optimizer,
                  loss_fn: Callable[[torch.nn.Module, dict], torch.Tensor], batches: list[dict],
                  steps: int, device: torch.device) -> float:
    """Seconds of `steps` training steps (forward, backward, optimiser step) cycling over
    `batches`, after one warm-up step that is not counted."""
    elapsed = 0.0
    for i in range(steps + 1):
        b = {k: v.to(device) if isinstance(v, torch.Tensor) else v
             for k, v in batches[i % len(batches)].items()}
        _sync(device)
        start = time.perf_counter()
        loss = loss_fn(model, b)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        _sync(device)
        if i:  # the first step builds caches (text, allocator): not counted
            elapsed += time.perf_counter() - start
    return elapsed


def time_acting(config: BiFoldConfig, context: int, device: torch.device, calls: int,
                image: int) -> float:
    """Seconds per act() with a full context, after one warm-up call."""
    policy = untrained_policy(BIFOLD, build_model(config, context, 0).to(device), config)
    return act_seconds(policy, observation(context, image, np.random.default_rng(1)), calls)


def act_seconds(policy: Policy, obs: Observation, calls: int) -> float:
    """Seconds per `policy.act(obs)`, after one warm-up call."""
    policy.act(obs)
    start = time.perf_counter()
    for _ in range(calls):
        policy.act(obs)
    return (time.perf_counter() - start) / calls


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", action="append", choices=sorted(PRESETS),
                        help="repeatable (default: tiny and small)")
    parser.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    parser.add_argument("--steps", type=int, default=6, help="timed training steps")
    parser.add_argument("--calls", type=int, default=5, help="timed act() calls")
    parser.add_argument("--samples", type=int, default=1600,
                        help="training samples of the full run (for the estimate)")
    parser.add_argument("--scratch", action="store_true",
                        help="build SigLIP towers from configs instead of downloading")
    parser.add_argument("--image", type=int, default=224, help="observation size (px)")
    parser.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: as is)")
    parser.add_argument("--method", default="bifold", choices=("bifold", "deng",
                                                               "foldsformer", "cliport"))
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    print(f"torch {torch.__version__}, device {device}, {torch.get_num_threads()} threads")
    if args.method == "deng":
        deng_main(args, device)
        return
    if args.method == "foldsformer":
        foldsformer_main(args, device)
        return
    if args.method == "cliport":
        cliport_main(args, device)
        return
    for name in args.preset or ["tiny", "small"]:
        config = scratch(PRESETS[name]) if args.scratch else PRESETS[name]
        try:
            build_model(config, 0, 0)
        except OSError as err:  # no network / no cached weights: the same architecture
            print(f"{name}: cannot load pretrained towers ({str(err).splitlines()[0]}); "
                  "building them from scratch")
            config = scratch(config)
        trainable, total = count_parameters(build_model(config, 3, 0))
        print(f"{name}: {trainable / 1e6:.2f}M trainable of {total / 1e6:.2f}M parameters, "
              f"batch {config.batch_size}, {config.epochs} epochs")
        per_sample = {}
        for context in (3, 0):
            per_sample[context] = time_training(config, context, device, args.steps,
                                                args.image)
            act = time_acting(config, context, device, args.calls, args.image)
            variant = "bifold" if context else "bifold_no_context"
            # validation (5% of episodes) costs about a third of a training sample each
            minutes = per_sample[context] * args.samples * config.epochs * 1.02 / 60
            print(f"  {variant:18s} train {per_sample[context] * 1e3:7.1f} ms/sample "
                  f"({1 / per_sample[context]:6.1f} samples/s)   act {act * 1e3:7.1f} ms   "
                  f"est. {args.samples} samples x {config.epochs} epochs: {minutes:6.1f} min")


def cloth_frame(image: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(depth, mask): a flat cloth, a rectangle of random size and place, 5 mm above the
    table (depth 1 m, the harness's camera height)."""
    depth = np.ones((image, image), np.float32)
    mask = np.zeros((image, image), bool)
    h, w = rng.integers(image // 4, 3 * image // 5, size=2)
    top, left = rng.integers(image // 10, image - max(h, w) - image // 10, size=2)
    mask[top:top + h, left:left + w] = True
    depth[mask] = 0.995
    return depth, mask


def deng_batch(config, size: int, image: int, rng: np.random.Generator
               ) -> tuple[dict, float]:
    """A DengSamples-shaped batch, and the seconds per sample its data took: the shared
    augmentation of the frame (baselines/common/augment.py) and the graph's sampling."""
    from baselines.common.augment import transform_images
    from baselines.deng.data import graph_inputs
    from baselines.deng.points import nearest_point, pixel_point

    camera, rows, start = Camera(width=image, height=image), [], time.perf_counter()
    for _ in range(size):
        depth, mask = cloth_frame(image, rng)
        rgb = np.zeros((image, image, 3), np.uint8)
        _, depth, mask = transform_images([rgb, depth, mask], 0.0, (0.0, 0.0))
        depth_input, points, valid = graph_inputs(depth, mask, camera, config)
        vs, us = np.nonzero(mask)
        pick = np.array([us[0] + 0.5, vs[0] + 0.5])
        node = nearest_point(points[valid], pixel_point(pick, depth, camera))
        rows.append((depth_input, points, valid, node, pick))
    seconds = (time.perf_counter() - start) / size
    place = rng.uniform(40, image - 40, size=(size, 2, 2)).astype(np.float32)
    return {"depth_input": torch.from_numpy(np.stack([r[0] for r in rows])),
            "points": torch.from_numpy(np.stack([r[1] for r in rows])),
            "points_valid": torch.from_numpy(np.stack([r[2] for r in rows])),
            "pick_node": torch.tensor([[0, r[3]] for r in rows]),
            "place_px": torch.from_numpy(place),
            "arm_active": torch.tensor([[False, True]] * size),
            "instruction": [INSTRUCTIONS[i % len(INSTRUCTIONS)] for i in range(size)]}, seconds


def deng_main(args: argparse.Namespace, device: torch.device) -> None:
    """Deng et al.'s train ms/sample (its data work included) and act() latency."""
    from baselines.deng.config import CLIP_TEXT, MINILM
    from baselines.deng.config import PRESETS as DENG_PRESETS
    from baselines.deng.method import DengMethod

    deng = DengMethod()

    for name in args.preset or ["tiny", "small"]:
        if name == "paper":
            print(PAPER_ELSEWHERE.format(method="deng"))
            continue
        config = DENG_PRESETS[name]
        if args.scratch and config.text_model == CLIP_TEXT:  # CLIP text base, random
            config = replace(config, text_model="", text_tokenizer=MINILM)
        model = deng.new_model(config, 0, 0).to(device).train()
        trainable, total = count_parameters(model)
        print(f"deng {name}: {trainable / 1e6:.2f}M trainable of {total / 1e6:.2f}M "
              f"parameters, batch {config.batch_size}, {config.epochs} epochs")
        optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=0.0)
        loss_fn, rng = deng.parts().loss(config), np.random.default_rng(0)
        built = [deng_batch(config, config.batch_size, args.image, rng)
                 for _ in range(min(args.steps, 4))]
        graph_s = float(np.mean([s for _, s in built]))
        elapsed = train_seconds(model, optimizer, loss_fn, [b for b, _ in built], args.steps,
                                device)
        per_sample = elapsed / (args.steps * config.batch_size) + graph_s
        policy = untrained_policy(deng, model, config)
        depth, mask = cloth_frame(args.image, np.random.default_rng(1))
        obs = Observation(rgb=np.zeros((args.image, args.image, 3), np.uint8), depth=depth,
                          mask=mask, camera=Camera(width=args.image, height=args.image),
                          instruction=INSTRUCTIONS[0], task="corner", step_index=0)
        act = act_seconds(policy, obs, args.calls)
        minutes = per_sample * args.samples * config.epochs * 1.02 / 60
        print(f"  deng  train {per_sample * 1e3:7.1f} ms/sample ({1 / per_sample:6.1f} "
              f"samples/s; data {graph_s * 1e3:.1f} ms of it)   act {act * 1e3:7.1f} ms   "
              f"est. {args.samples} samples x {config.epochs} epochs: {minutes:6.1f} min")


def foldsformer_batch(config, size: int, image: int, rng: np.random.Generator
                      ) -> tuple[dict, float]:
    """A FoldsformerSamples-shaped batch, and the seconds per sample its data took: the
    shared augmentation of the frame and its subgoals and the frame stack."""
    from baselines.common.augment import transform_images
    from baselines.foldsformer.inputs import frame_stack

    rows, start = [], time.perf_counter()
    for i in range(size):
        depth, mask = cloth_frame(image, rng)
        goals = [cloth_frame(image, rng)[0] for _ in range(2 + i % 3)]
        rgb = np.zeros((image, image, 3), np.uint8)
        _, depth, mask, *goals = transform_images([rgb, depth, mask, *goals], 1.0, (1.0, 1.0))
        rows.append(frame_stack(depth, goals, 1.0, config.height_scale_m,
                                config.subgoal_slots))
    seconds = (time.perf_counter() - start) / size
    pick = rng.uniform(40, image - 40, size=(size, 2, 2)).astype(np.float32)
    return {"frames": torch.from_numpy(np.stack([r[0] for r in rows])),
            "frames_valid": torch.from_numpy(np.stack([r[1] for r in rows])),
            "pick_px": torch.from_numpy(pick),
            "place_px": torch.from_numpy(pick[:, ::-1].copy())}, seconds


def foldsformer_main(args: argparse.Namespace, device: torch.device) -> None:
    """Foldsformer's train ms/sample (its data work included) and act() latency (four
    subgoals, the longest episode)."""
    from baselines.foldsformer.config import PRESETS as FOLDSFORMER_PRESETS
    from baselines.foldsformer.method import FoldsformerMethod

    foldsformer = FoldsformerMethod()

    for name in args.preset or ["tiny", "small"]:
        config = FOLDSFORMER_PRESETS[name]
        model = foldsformer.new_model(config, 0, 0).to(device).train()
        trainable, total = count_parameters(model)
        print(f"foldsformer {name}: {trainable / 1e6:.2f}M trainable of {total / 1e6:.2f}M "
              f"parameters, batch {config.batch_size}, {config.epochs} epochs")
        optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=0.0)
        loss_fn, rng = foldsformer.parts().loss(config), np.random.default_rng(0)
        built = [foldsformer_batch(config, config.batch_size, args.image, rng)
                 for _ in range(min(args.steps, 4))]
        data_s = float(np.mean([s for _, s in built]))
        cpu = time.process_time()  # CPU seconds of every thread (printed below)
        elapsed = train_seconds(model, optimizer, loss_fn, [b for b, _ in built], args.steps,
                                device)
        cpu_sample = (time.process_time() - cpu) / ((args.steps + 1) * config.batch_size)
        per_sample = elapsed / (args.steps * config.batch_size) + data_s
        policy = untrained_policy(foldsformer, model, config)
        depth, mask = cloth_frame(args.image, np.random.default_rng(1))
        goals = tuple(cloth_frame(args.image, np.random.default_rng(2 + k))[0]
                      for k in range(config.subgoal_slots))
        obs = Observation(rgb=np.zeros((args.image, args.image, 3), np.uint8), depth=depth,
                          mask=mask, camera=Camera(width=args.image, height=args.image),
                          instruction=INSTRUCTIONS[0], task="corner", step_index=0,
                          subgoals=goals)
        cpu = time.process_time()
        act = act_seconds(policy, obs, args.calls)
        cpu_act = (time.process_time() - cpu) / (args.calls + 1)
        minutes = per_sample * args.samples * config.epochs * 1.02 / 60
        print(f"  foldsformer  train {per_sample * 1e3:7.1f} ms/sample ({1 / per_sample:6.1f} "
              f"samples/s; data {data_s * 1e3:.1f} ms of it)   act {act * 1e3:7.1f} ms   "
              f"est. {args.samples} samples x {config.epochs} epochs: {minutes:6.1f} min")
        # with --threads 1 these hardly depend on other load (more threads spin while
        # descheduled); on 2 idle cores the wall time is below them
        print(f"  foldsformer  CPU seconds, all threads: train {cpu_sample * 1e3:7.1f} "
              f"ms/sample (model only)   act {cpu_act * 1e3:7.1f} ms")


def cliport_batch(size: int, image: int, rng: np.random.Generator) -> tuple[dict, float]:
    """A CLIPortSamples-shaped batch, and the seconds per sample its data took: the shared
    augmentation of RGB, depth and mask, and CLIPort's input function."""
    from baselines.cliport.inputs import network_inputs
    from baselines.common.augment import transform_images

    camera, rows, start = Camera(width=image, height=image), [], time.perf_counter()
    for _ in range(size):
        depth, mask = cloth_frame(image, rng)
        rgb = rng.integers(0, 255, (image, image, 3), np.uint8)
        rgb, depth, mask = transform_images([rgb, depth, mask], 1.0, (1.0, 1.0))
        rows.append(network_inputs(rgb, depth, camera))
    seconds = (time.perf_counter() - start) / size
    pick = rng.uniform(40, image - 40, size=(size, 2, 2)).astype(np.float32)
    return {"rgb": torch.stack([r["rgb"] for r in rows]),
            "height": torch.stack([r["height"] for r in rows]),
            "instruction": [INSTRUCTIONS[i % len(INSTRUCTIONS)] for i in range(size)],
            "pick_px": torch.from_numpy(pick),
            "place_px": torch.from_numpy(pick[:, ::-1].copy())}, seconds


def cliport_main(args: argparse.Namespace, device: torch.device) -> None:
    """CLIPort's train ms/sample (its data work included) and act() latency."""
    from baselines.cliport.config import CLIP_BASE
    from baselines.cliport.config import PRESETS as CLIPORT_PRESETS
    from baselines.cliport.method import CLIPortMethod

    cliport = CLIPortMethod()

    def from_configs(config):  # CLIP ViT-B/16's vision architecture, CLIP's base text
        vision = {"vision_model": "", "vision_config": {"patch_size": 16}}
        text = {"text_model": "", "text_config": {}, "text_tokenizer": MINILM}
        return replace(config, **(vision if config.vision_model == CLIP_BASE else {}),
                       **(text if config.text_model == CLIP_BASE else {}))

    for name in args.preset or ["tiny", "small"]:
        if name == "paper":
            print(PAPER_ELSEWHERE.format(method="cliport"))
            continue
        config = from_configs(CLIPORT_PRESETS[name]) if args.scratch else CLIPORT_PRESETS[name]
        try:
            model = cliport.new_model(config, 0, 0)
        except OSError as err:  # no network / no cached weights: the same architecture
            print(f"{name}: cannot load CLIP ({str(err).splitlines()[0]}); building it "
                  "from configs")
            config = from_configs(config)
            model = cliport.new_model(config, 0, 0)
        model = model.to(device).train()
        trainable, total = count_parameters(model)
        print(f"cliport {name}: {trainable / 1e6:.2f}M trainable of {total / 1e6:.2f}M "
              f"parameters, batch {config.batch_size}, {config.epochs} epochs, "
              f"{config.n_rotations} rotations, streams at {config.image_size} px")
        optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad],
                                      lr=config.lr, weight_decay=0.0)
        loss_fn, rng = cliport.parts().loss(config), np.random.default_rng(0)
        built = [cliport_batch(config.batch_size, args.image, rng)
                 for _ in range(min(args.steps, 4))]
        data_s = float(np.mean([s for _, s in built]))
        cpu = time.process_time()  # CPU seconds of every thread (printed below)
        elapsed = train_seconds(model, optimizer, loss_fn, [b for b, _ in built], args.steps,
                                device)
        cpu_sample = (time.process_time() - cpu) / ((args.steps + 1) * config.batch_size)
        per_sample = elapsed / (args.steps * config.batch_size) + data_s
        depth, mask = cloth_frame(args.image, np.random.default_rng(1))
        obs = Observation(rgb=np.random.default_rng(2).integers(
                              0, 255, (args.image, args.image, 3), np.uint8),
                          depth=depth, mask=mask,
                          camera=Camera(width=args.image, height=args.image),
                          instruction=INSTRUCTIONS[0], task="corner", step_index=0)
        cpu = time.process_time()
        act = act_seconds(untrained_policy(cliport, model, config), obs, args.calls)
        cpu_act = (time.process_time() - cpu) / (args.calls + 1)
        minutes = per_sample * args.samples * config.epochs * 1.02 / 60
        print(f"  cliport  train {per_sample * 1e3:7.1f} ms/sample ({1 / per_sample:6.1f} "
              f"samples/s; data {data_s * 1e3:.1f} ms of it)   act {act * 1e3:7.1f} ms   "
              f"est. {args.samples} samples x {config.epochs} epochs: {minutes:6.1f} min")
        # with --threads 1 these hardly depend on other load (docs/cliport.md, "Speed")
        print(f"  cliport  CPU seconds, all threads: train {cpu_sample * 1e3:7.1f} "
              f"ms/sample (model only)   act {cpu_act * 1e3:7.1f} ms")


if __name__ == "__main__":
    main()
