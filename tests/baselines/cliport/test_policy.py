"""Acting with CLIPort and keeping it: the pick on the cloth mask and the place from the
transport around it, batched acting, the picture hook, save/load round trips, a tiny CLIP
loaded from a local directory with no network, and training on a dataset written to disk
through the registered method's code path. The `tiny` preset throughout."""

from __future__ import annotations

from dataclasses import asdict, replace
from types import SimpleNamespace

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.cliport.config import PRESETS, CLIPortConfig  # noqa: E402
from baselines.cliport.data import CLIPortSamples  # noqa: E402
from baselines.cliport.inputs import height_map, observation_batch  # noqa: E402
from baselines.cliport.method import CLIPortMethod  # noqa: E402
from baselines.common.data import DemoTorchDataset  # noqa: E402
from baselines.common.heatmaps import argmax_pixels  # noqa: E402
from harness.camera import Camera  # noqa: E402
from harness.cli import main  # noqa: E402
from harness.data import DatasetWriter, DemoDataset, DemoEpisode, DemoStep  # noqa: E402
from harness.methods.registry import list_methods  # noqa: E402
from harness.types import Observation  # noqa: E402


def build_policy(config, seed=0):
    return CLIPortMethod().build(asdict(config), seed)


def load_policy(directory):
    return CLIPortMethod().load(directory)


def datasets(demos, config, seed):
    return CLIPortMethod().datasets(demos, config, seed)


def decide(policy, observation):
    """The pick, place, rotation bin and both logit maps of one observation, as acting
    computes them (baselines/cliport/learner.py)."""
    inputs = observation_batch([observation])
    model = policy.model
    model.sentence.text.remember([observation.instruction])
    with torch.no_grad():
        enc = model.encode(inputs["rgb"], inputs["height"], [observation.instruction])
        pick_logits = model.pick_logits(enc).float()
        mask = torch.from_numpy(np.asarray(observation.mask, bool))[None]
        pick = argmax_pixels(pick_logits, mask)
        place_logits = model.place_logits(enc, pick)[0].float()
    h, w = place_logits.shape[-2:]
    index = int(place_logits.argmax())
    rotation, row, col = index // (h * w), (index // w) % h, index % w
    return SimpleNamespace(pick=tuple(map(float, pick[0])), place=(col + 0.5, row + 0.5),
                           rotation=rotation, pick_logits=pick_logits[0],
                           place_logits=place_logits)

SIZE = 64
CAMERA = Camera(width=SIZE, height=SIZE)
CLOTH_DEPTH = 0.99  # 1 cm above the table, the camera 1 m up
INSTRUCTIONS = ["Fold the top left corner to the centre.",
                "Fold the cloth in half, from the left to the right."]
TINY = PRESETS["tiny"]


def cloth(seed: int, side: int = 24) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rgb, depth, mask) of a flat square cloth of random colour and place."""
    rng = np.random.default_rng(seed)
    top, left = rng.integers(6, SIZE - side - 6, size=2)
    mask = np.zeros((SIZE, SIZE), bool)
    mask[top:top + side, left:left + side] = True
    depth = np.where(mask, CLOTH_DEPTH, 1.0).astype(np.float32)
    rgb = np.full((SIZE, SIZE, 3), 90, np.uint8)
    rgb[mask] = rng.integers(120, 255, 3)
    return rgb, depth, mask


def observation(instruction: str = INSTRUCTIONS[0], seed: int = 0,
                mask: np.ndarray | None = None) -> Observation:
    rgb, depth, own = cloth(seed)
    return Observation(rgb=rgb, depth=depth, mask=own if mask is None else mask,
                       camera=CAMERA, instruction=instruction, task="corner", step_index=0)


@pytest.fixture(scope="module")
def policy():
    return build_policy(TINY, seed=0)


# -- acting ------------------------------------------------------------------------------


def _far_mask(pick_logits: torch.Tensor) -> np.ndarray:
    """A 5 x 5 px mask in the quadrant opposite the unconstrained pick argmax."""
    row, col = divmod(int(pick_logits.argmax()), SIZE)
    r0 = 6 if row >= SIZE // 2 else SIZE - 11
    c0 = 6 if col >= SIZE // 2 else SIZE - 11
    mask = np.zeros((SIZE, SIZE), bool)
    mask[r0:r0 + 5, c0:c0 + 5] = True
    assert not mask[row, col]
    return mask


def test_the_pick_lands_on_the_mask_and_the_place_is_the_transports_argmax(policy):
    free = decide(policy, observation())
    obs = observation(mask=_far_mask(free.pick_logits))
    decision = decide(policy, obs)
    action = policy.act(obs)
    (u, v), (pu, pv) = action.right.pick, action.right.place
    assert action.left is None and (u, v) == decision.pick
    assert obs.mask[int(v), int(u)], "the pick must lie on the cloth mask"
    # the mask pixel nearest the attention's own argmax
    row, col = divmod(int(decision.pick_logits.argmax()), SIZE)
    rows, cols = np.nonzero(obs.mask)
    assert (int(v) - row) ** 2 + (int(u) - col) ** 2 == ((rows - row) ** 2
                                                         + (cols - col) ** 2).min()
    # the transport ran around the snapped pick; the place is its argmax over pixels x
    # rotations, and the rotation bin is reported
    model = policy.model
    with torch.no_grad():
        inputs = observation_batch([obs])
        enc = model.encode(inputs["rgb"], inputs["height"], [obs.instruction])
        place = model.place_logits(enc, torch.tensor([[u, v]]))[0]
    assert torch.equal(place, decision.place_logits)
    assert place[decision.rotation, int(pv), int(pu)] == place.max()
    assert place.shape == (TINY.n_rotations, SIZE, SIZE)


def test_the_picture_hook_gives_the_last_actions_heatmaps(policy):
    obs = observation(seed=1)
    action = policy.act(obs)
    maps = policy.last_heatmaps()
    assert maps["pick"].shape == maps["place"].shape == (SIZE, SIZE)
    row, col = np.unravel_index(np.argmax(maps["place"]), maps["place"].shape)
    assert action.right.place == (col + 0.5, row + 0.5)
    assert maps["pick"].sum() == pytest.approx(1.0, abs=1e-4)


def test_act_batch_is_act_per_observation(policy):
    observations = [observation(INSTRUCTIONS[i % 2], seed=i) for i in range(3)]
    assert policy.act_batch(observations) == [policy.act(o) for o in observations]


def test_save_and_load_give_identical_outputs(tmp_path):
    policy = build_policy(TINY, seed=5)
    with torch.no_grad():  # weights no fresh build has: loading must really restore them
        for p in policy.model.parameters():
            p.add_(0.01 * torch.randn_like(p))
    obs = observation(INSTRUCTIONS[1], seed=3)
    before = decide(policy, obs)
    policy.save(tmp_path)
    loaded = CLIPortMethod().load(tmp_path)
    after = decide(loaded, obs)
    assert torch.equal(after.pick_logits, before.pick_logits)
    assert torch.equal(after.place_logits, before.place_logits)
    assert loaded.act(obs) == policy.act(obs)
    assert load_policy(tmp_path).config == policy.config == asdict(TINY)
    fresh = decide(build_policy(TINY, seed=0), obs)
    assert not torch.equal(fresh.pick_logits, before.pick_logits)


# -- CLIP from a local directory, offline -------------------------------------------------


@pytest.fixture(scope="module")
def clip_dir(tmp_path_factory):
    """A tiny CLIP checkpoint directory as `save_pretrained` writes one: the joint CLIPModel
    and a byte-level BPE CLIPTokenizer (every byte a token, no merges). Returns
    (directory, the saved model)."""
    from tokenizers import pre_tokenizers
    from transformers import CLIPConfig, CLIPModel, CLIPTokenizer

    directory = tmp_path_factory.mktemp("clip")
    alphabet = sorted(pre_tokenizers.ByteLevel.alphabet())
    vocab = {"<|startoftext|>": 0, "<|endoftext|>": 1}
    for token in alphabet + [a + "</w>" for a in alphabet]:
        vocab[token] = len(vocab)
    CLIPTokenizer(vocab=vocab, merges=[], model_max_length=16).save_pretrained(directory)
    text = {"hidden_size": 32, "num_hidden_layers": 2, "num_attention_heads": 2,
            "intermediate_size": 64, "max_position_embeddings": 16, "vocab_size": len(vocab),
            "bos_token_id": 0, "eos_token_id": 1, "pad_token_id": 1, "projection_dim": 24}
    vision = {"hidden_size": 32, "num_hidden_layers": 2, "num_attention_heads": 2,
              "intermediate_size": 64, "image_size": 64, "patch_size": 16, "projection_dim": 24}
    torch.manual_seed(0)
    model = CLIPModel(CLIPConfig(text_config=text, vision_config=vision, projection_dim=24))
    with torch.no_grad():  # weights no initialisation gives (layer norms included)
        g = torch.Generator().manual_seed(123)
        for p in model.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=g))
    model.save_pretrained(directory)
    return directory, model.eval()


def test_clip_loads_from_a_local_directory_offline(clip_dir, offline, tmp_path):
    from transformers import CLIPTokenizer

    directory, saved = clip_dir
    overrides = {"vision_model": str(directory), "text_model": str(directory),
                 "text_tokenizer": "", "vision_train": "frozen", "text_max_length": 16}
    config = replace(TINY, **overrides)
    policy = CLIPortMethod().build(asdict(config), seed=0)
    model = policy.model
    assert isinstance(model.sentence.text.tokenizer, CLIPTokenizer)  # the directory's own
    # the weights are the directory's, frozen
    state = saved.state_dict()
    for key, value in model.vision.state_dict().items():
        assert torch.equal(value, state[f"vision_model.{key}"]), key
    for key, value in model.sentence.text.tower.state_dict().items():
        assert torch.equal(value, state[key]), key  # text_model.*, text_projection
    assert not any(p.requires_grad for p in model.vision.parameters())
    assert not any(p.requires_grad for p in model.sentence.parameters())
    # the sentence embedding is CLIP's own: the end-of-text token through the projection
    tokens = model.sentence.text.tokenizer(INSTRUCTIONS, padding="max_length",
                                           truncation=True, max_length=16,
                                           return_tensors="pt")
    with torch.no_grad():
        expected = saved.get_text_features(**tokens)
        expected = getattr(expected, "pooler_output", expected)
        assert torch.allclose(model.sentence(INSTRUCTIONS), expected, atol=1e-5)
    # and a checkpoint restores it, still offline, reading the same directory
    obs = observation(seed=2)
    before = decide(policy, obs)
    policy.save(tmp_path)
    again = decide(load_policy(tmp_path), obs)
    assert torch.equal(again.place_logits, before.place_logits)
    assert again.pick == before.pick


# -- a dataset on disk, trained through the method ------------------------------------------


def _episode(seed: int) -> DemoEpisode:
    steps = []
    for k in range(2):
        rgb, depth, mask = cloth(seed * 10 + k)
        rows, cols = np.nonzero(mask)
        pick = (cols[0] + 0.5, rows[0] + 0.5)  # the cloth's top-left pixel
        place = (cols.mean() + 0.5, rows.mean() + 0.5)
        steps.append(DemoStep.one_arm(
            "right", pick, place, np.zeros(3), np.ones(3), instruction=INSTRUCTIONS[k],
            subtask=f"s{k}", index=k, training=True, rgb=rgb, depth=depth, mask=mask,
            positions_before=np.zeros((4, 3)), positions_after=np.ones((4, 3))))
    rgb, depth, mask = cloth(seed * 10 + 9)
    return DemoEpisode(task="corner", subtask="s", split="train", seed=seed,
                       camera=CAMERA.to_dict(), steps=tuple(steps), final_rgb=rgb,
                       final_depth=depth, final_mask=mask)


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> DemoDataset:
    path = tmp_path_factory.mktemp("demos") / "corner"
    with DatasetWriter(path, {"task": "corner"}, {}) as writer:
        for seed in range(3):
            writer.add_episode(_episode(seed))
    return DemoDataset(path)


def test_samples_and_observations_share_one_input_function(demos):
    """A training sample's inputs are what acting builds from the same step's observation."""
    samples = CLIPortSamples(DemoTorchDataset(demos, context_frames=0, val_fraction=0.0))
    assert len(samples) == 6
    for i in (0, 5):
        sample, obs = samples[i], samples.base.observation(i)
        acting = observation_batch([obs])
        assert torch.equal(sample["rgb"], acting["rgb"][0])
        assert torch.equal(sample["height"], acting["height"][0])
        assert torch.allclose(sample["height"][torch.from_numpy(obs.mask)],
                              torch.tensor(1.0), atol=1e-4)  # 1 cm of cloth
        assert float(sample["height"][~torch.from_numpy(obs.mask)].abs().max()) == 0.0
    assert torch.equal(height_map(np.array([[np.nan, 1.2]], np.float32), CAMERA),
                       torch.zeros(1, 2))
    # augmentation moves the height with the labels: the augmented pick stays on cloth
    train, _ = datasets(demos, replace(TINY, augment=True), seed=0)
    for i in range(len(train)):
        sample = train[i]
        u, v = sample["pick_px"][1].tolist()
        assert sample["height"][int(v), int(u)] > 0.5


def test_training_on_a_dataset_on_disk_gives_a_policy_that_acts(demos, tmp_path):
    config = asdict(replace(TINY, epochs=2, batch_size=3))
    policy = CLIPortMethod().train(demos, config, tmp_path / "run", seed=0, device="cpu")
    assert (tmp_path / "run" / "checkpoints" / "last" / "model.safetensors").exists()
    log = (tmp_path / "run" / "log.csv").read_text().splitlines()
    assert log[0] == "epoch,step,train_loss,val_loss" and log[-1].startswith("2,4,")
    assert policy.epoch == 2 and policy.config == config
    obs = DemoTorchDataset(demos, context_frames=0).observation(1)
    u, v = policy.act(obs).right.pick
    assert obs.mask[int(v), int(u)]
    # the same seed gives the same weights (resuming the finished run changes nothing)
    again = CLIPortMethod().train(demos, config, tmp_path / "again", seed=0, device="cpu")
    for (name, a), b in zip(policy.model.state_dict().items(),
                            again.model.state_dict().values(), strict=True):
        assert torch.equal(a, b), name


# -- imports and registration ----------------------------------------------------------


def test_no_module_imports_the_protocol(import_rules):
    import_rules.check_package("baselines.cliport", {
        "config", "method", "inputs", "text", "streams", "transport", "model", "data",
        "loss", "learner"})


def test_the_method_module_imports_no_torch(import_rules):
    loaded = import_rules.loaded("baselines.cliport.method")
    assert "torch" not in loaded and "transformers" not in loaded


def test_the_method_declares_its_presets():
    method = CLIPortMethod()
    assert method.needs_training and method.batched and method.context_frames == 0
    assert set(method.presets) == {"tiny", "small", "paper"}
    assert method.default_preset == "small"
    assert isinstance(method.presets["paper"], CLIPortConfig)


@pytest.mark.skipif("cliport" not in list_methods(),
                    reason="the cliport entry point is not installed (pip install -e .)")
@pytest.mark.slow
def test_run_trains_and_evaluates_the_tiny_preset(tmp_path, shared_cache, capsys):
    """`harness run` end to end, in this process: two tiny corner demonstrations (built, or
    found in the run's shared cache, tests/conftest.py), the tiny preset, one evaluation
    episode (the tiny simulator preset)."""
    out = tmp_path / "run"
    code = main(["run", "--method", "cliport", "--task", "corner", "--preset", "tiny",
                 "--method-preset", "tiny", "--demos", "2", "--episodes", "1", "--split", "si",
                 "--device", "cpu", "--workers", "1", "--no-progress", "--out", str(out),
                 "--cache", str(shared_cache)])  # about 30 s on 2 idle cores
    done = capsys.readouterr()
    assert code == 0, done.err[-3000:]
    assert any(line.startswith("| cliport | corner |") for line in done.out.splitlines())
    assert (out / "checkpoint" / "policy" / "model.safetensors").exists()
