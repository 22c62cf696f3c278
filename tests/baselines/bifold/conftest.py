"""BiFold test helpers: tiny configs built here, synthetic batches and observations, and a
tiny SigLIP (both towers and a SentencePiece tokenizer, as a Hugging Face SigLIP checkpoint
holds them) saved with `save_pretrained` for the offline-loading tests."""

from __future__ import annotations

import io
from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")
pytest.importorskip("peft")

from baselines.bifold.config import MINILM, PRESETS, BiFoldConfig  # noqa: E402
from harness.camera import Camera  # noqa: E402
from harness.types import Keyframe, Observation  # noqa: E402

IMAGE = 224
INSTRUCTIONS = ["Fold the top left corner to the centre.",
                "Fold the cloth in half, from the left to the right."]
# a tiny SigLIP text tower with the bundled MiniLM's tokenizer (its 30,522 ids fit the
# default 32,000-token vocabulary): no pretrained text weights to load, so a test model
# builds in a fraction of a second
SCRATCH_TEXT = {"hidden_size": 32, "num_hidden_layers": 1, "num_attention_heads": 2,
                "intermediate_size": 64, "max_position_embeddings": 16}


def tiny(**changes) -> BiFoldConfig:
    """The `tiny` preset with a from-scratch text tower (fast), then `changes`."""
    base = replace(PRESETS["tiny"], text_model="", text_config=SCRATCH_TEXT,
                   text_tokenizer=MINILM, text_train="full")
    return replace(base, **changes)


def rgb_batch(batch: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (batch, 3, IMAGE, IMAGE), generator=g, dtype=torch.uint8)


def context_batch(batch: int, frames: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (batch, frames, 3, IMAGE, IMAGE), generator=g,
                         dtype=torch.uint8)


def training_batch(batch: int, frames: int, seed: int = 0) -> dict:
    """A DemoTorchDataset-shaped batch: images, context, instructions, per-arm labels."""
    g = torch.Generator().manual_seed(seed)
    pick = torch.rand(batch, 2, 2, generator=g) * 150 + 37
    place = torch.rand(batch, 2, 2, generator=g) * 150 + 37
    valid = torch.tensor([[s >= frames - min(i, frames) for s in range(frames)]
                          for i in range(batch)], dtype=torch.bool).reshape(batch, frames)
    return {"rgb": rgb_batch(batch, seed + 1), "context_rgb": context_batch(batch, frames,
                                                                           seed + 2),
            "context_valid": valid,
            "instruction": [INSTRUCTIONS[i % 2] for i in range(batch)],
            "pick_px": pick, "place_px": place}


def observation(instruction: str, mask: np.ndarray | None = None, context: int = 3,
                seed: int = 0) -> Observation:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (IMAGE, IMAGE, 3), dtype=np.uint8)
    depth = np.ones((IMAGE, IMAGE), np.float32)
    if mask is None:
        mask = np.zeros((IMAGE, IMAGE), bool)
        mask[60:160, 60:160] = True
    frames = tuple(Keyframe(rng.integers(0, 256, (IMAGE, IMAGE, 3), dtype=np.uint8), depth,
                            mask, instruction) for _ in range(context))
    return Observation(rgb=rgb, depth=depth, mask=mask, camera=Camera(),
                       instruction=instruction, task="corner", step_index=context,
                       context=frames)


SIGLIP_TEXT = {"hidden_size": 32, "num_hidden_layers": 2, "num_attention_heads": 2,
               "intermediate_size": 64, "max_position_embeddings": 16, "vocab_size": 64,
               "pad_token_id": 1, "bos_token_id": 1, "eos_token_id": 1}
SIGLIP_VISION = {"hidden_size": 32, "num_hidden_layers": 2, "num_attention_heads": 2,
                 "intermediate_size": 64, "image_size": 64, "patch_size": 16}
LORA_LAYERS = 2  # both towers: SIGLIP_TEXT / SIGLIP_VISION num_hidden_layers


@pytest.fixture(scope="session")
def siglip_dir(tmp_path_factory):
    """A tiny SigLIP checkpoint directory, as `save_pretrained` writes one: the joint
    SiglipModel (vision and text towers) and a SiglipTokenizer on a SentencePiece model
    trained here. Returns (directory, the saved model's state dict)."""
    spm = pytest.importorskip("sentencepiece")
    from transformers import SiglipConfig, SiglipModel, SiglipTokenizer

    directory = tmp_path_factory.mktemp("siglip")
    sentences = [*INSTRUCTIONS, "Fold the bottom right corner onto the top left one.",
                 "Bring the left sleeve onto the body of the T-shirt.",
                 "Fold the trousers, the right leg over the left one."]
    model_file = io.BytesIO()
    # SigLIP's own layout of the special ids: <pad> 0, </s> 1, <unk> 2
    spm.SentencePieceTrainer.train(
        sentence_iterator=iter(sentences * 10), model_writer=model_file, vocab_size=64,
        hard_vocab_limit=False, model_type="unigram", pad_id=0, eos_id=1, unk_id=2,
        bos_id=-1, minloglevel=2)
    (directory / "spiece.model").write_bytes(model_file.getvalue())
    SiglipTokenizer(vocab_file=str(directory / "spiece.model"),
                    model_max_length=16).save_pretrained(directory)
    torch.manual_seed(0)
    model = SiglipModel(SiglipConfig(text_config=SIGLIP_TEXT, vision_config=SIGLIP_VISION))
    with torch.no_grad():  # weights no initialisation gives (layer norms included)
        g = torch.Generator().manual_seed(123)
        for p in model.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=g))
    model.save_pretrained(directory)
    return directory, {k: v.clone() for k, v in model.state_dict().items()}


def build_policy(config, context_frames: int = 3, seed: int = 0):
    """A BiFold policy of the typed `config`, with or without context keyframes."""
    from dataclasses import asdict

    from baselines.bifold.method import BiFoldMethod, BiFoldNoContextMethod

    method = BiFoldMethod() if context_frames else BiFoldNoContextMethod()
    return method.build(asdict(config), seed)


def load_policy(directory):
    from baselines.bifold.method import BiFoldMethod

    return BiFoldMethod().load(directory)


def logits_of(policy, observation: Observation):
    """(2, H, W) logits of one observation, as acting computes them."""
    from baselines.bifold.inputs import observation_inputs

    rgb, ctx, valid = observation_inputs([observation], policy.model.context_frames)
    policy.model.text.remember([observation.instruction])
    with torch.no_grad():
        return policy.model(rgb, [observation.instruction], ctx, valid)[0].float()


class FixedLogits(torch.nn.Module):
    """A model whose output is given, so a test can take the loss of chosen maps."""

    def __init__(self, logits):
        super().__init__()
        self.logits = logits

    def forward(self, rgb, instructions, context_rgb=None, context_valid=None):
        return self.logits


@pytest.fixture(scope="session")
def bf():
    """The helpers above, for test modules (`--import-mode=importlib` puts no conftest on
    the import path)."""
    from importlib.util import module_from_spec, spec_from_file_location
    from pathlib import Path
    from types import SimpleNamespace

    spec = spec_from_file_location("bifold_official_state",
                                   Path(__file__).with_name("official_state.py"))
    official = module_from_spec(spec)
    spec.loader.exec_module(official)
    return SimpleNamespace(official=official, tiny=tiny, rgb_batch=rgb_batch,
                           context_batch=context_batch,
                           training_batch=training_batch, observation=observation,
                           build_policy=build_policy, load_policy=load_policy,
                           logits_of=logits_of, FixedLogits=FixedLogits,
                           INSTRUCTIONS=INSTRUCTIONS, IMAGE=IMAGE, LORA_LAYERS=LORA_LAYERS)
