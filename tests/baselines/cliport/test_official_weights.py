"""Official CLIPort weights into our `paper` architecture: the test writes a checkpoint
under the official code's names and shapes (read from cliport/models/: resnet_lat.py
`ResNet45_10s`, clip_lingunet_lat.py `CLIPLingUNetLat`, core/clip.py's RN50, the
streams' attribute names, Lightning's `state_dict` wrapper), for a narrow CLIP (stem width
8 for RN50's 64, so every width is an eighth), loads it through `load_official`, acts,
and checks that the weights landed; a wrong and a missing key are each refused in one
line naming it. Also: real CLIP weights read from a directory, and `offline_paper`."""

from __future__ import annotations

from dataclasses import asdict, replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.cliport.config import PRESETS, offline_paper  # noqa: E402
from baselines.cliport.method import CLIPortMethod  # noqa: E402
from baselines.common.official_weights import OfficialWeightsError  # noqa: E402
from baselines.common.options import MINILM  # noqa: E402
from harness.camera import Camera  # noqa: E402
from harness.types import Observation  # noqa: E402

W = 8  # CLIP's stem width: RN50's is 64
E, T, CTX, VOCAB = 16, 16, 16, 49408  # embedding, text width, context, CLIP's vocabulary
TINY_CLIP = {"embed_dim": E, "vision_layers": [1, 1, 1, 1], "vision_width": W,
             "context_length": CTX, "text_width": T, "text_heads": 2, "text_layers": 1}
DIM = 3  # the transport's key and query channels
CONFIG = replace(PRESETS["paper"], vision_model="", text_tokenizer=MINILM,
                 clip_config=TINY_CLIP, text_max_length=CTX, image_size=64, crop_size=32,
                 n_rotations=4)
SIZE = 64


# -- the official names and shapes, written from the official modules ---------------------


def conv(keys, name, cin, cout, k, bias=False):
    keys[f"{name}.weight"] = (cout, cin, k, k)
    if bias:
        keys[f"{name}.bias"] = (cout,)


def batchnorm(keys, name, c):
    for p in ("weight", "bias", "running_mean", "running_var"):
        keys[f"{name}.{p}"] = (c,)
    keys[f"{name}.num_batches_tracked"] = ()


def block(keys, name, cin, filters, project):
    """resnet.py ConvBlock (project) / IdentityBlock, batchnorm False (no BN tensors)."""
    f1, f2, f3 = filters
    conv(keys, f"{name}.conv1", cin, f1, 1)
    conv(keys, f"{name}.conv2", f1, f2, 3)
    conv(keys, f"{name}.conv3", f2, f3, 1)
    if project:
        conv(keys, f"{name}.shortcut.0", cin, f3, 1)


def stage(keys, name, cin, width, mid=None):
    m = width if mid is None else mid
    block(keys, f"{name}.0", cin, (m, m, width), True)
    block(keys, f"{name}.1", width, (m, m, width), False)


def resnet45(keys, p, out):
    """ResNet45_10s with 64 -> W: conv1, layer1..layer10, conv2."""
    conv(keys, f"{p}.conv1.0", 6, W, 3, bias=True)
    widths = [W, W, 2 * W, 4 * W, 8 * W, 16 * W, 8 * W, 4 * W, 2 * W, W, W // 2]
    for i in range(1, 11):
        stage(keys, f"{p}.layer{i}", widths[i - 1], widths[i])
    stage(keys, f"{p}.conv2", W // 2, out, mid=W // 4)


def clip_visual(keys, p):
    """core/clip.py ModifiedResNet, layers (1, 1, 1, 1), its attention pool included."""
    conv(keys, f"{p}.conv1", 3, W // 2, 3)
    batchnorm(keys, f"{p}.bn1", W // 2)
    conv(keys, f"{p}.conv2", W // 2, W // 2, 3)
    batchnorm(keys, f"{p}.bn2", W // 2)
    conv(keys, f"{p}.conv3", W // 2, W, 3)
    batchnorm(keys, f"{p}.bn3", W)
    inplanes = W
    for i in range(4):
        planes = W * 2 ** i
        b = f"{p}.layer{i + 1}.0"
        conv(keys, f"{b}.conv1", inplanes, planes, 1)
        batchnorm(keys, f"{b}.bn1", planes)
        conv(keys, f"{b}.conv2", planes, planes, 3)
        batchnorm(keys, f"{b}.bn2", planes)
        conv(keys, f"{b}.conv3", planes, 4 * planes, 1)
        batchnorm(keys, f"{b}.bn3", 4 * planes)
        conv(keys, f"{b}.downsample.0", inplanes, 4 * planes, 1)
        batchnorm(keys, f"{b}.downsample.1", 4 * planes)
        inplanes = 4 * planes
    keys[f"{p}.attnpool.positional_embedding"] = (50, inplanes)
    for proj in ("k_proj", "q_proj", "v_proj"):
        keys[f"{p}.attnpool.{proj}.weight"] = (inplanes, inplanes)
        keys[f"{p}.attnpool.{proj}.bias"] = (inplanes,)
    keys[f"{p}.attnpool.c_proj.weight"] = (E, inplanes)
    keys[f"{p}.attnpool.c_proj.bias"] = (E,)


def clip_text(keys, p):
    keys[f"{p}.token_embedding.weight"] = (VOCAB, T)
    keys[f"{p}.positional_embedding"] = (CTX, T)
    r = f"{p}.transformer.resblocks.0"
    keys[f"{r}.attn.in_proj_weight"] = (3 * T, T)
    keys[f"{r}.attn.in_proj_bias"] = (3 * T,)
    keys[f"{r}.attn.out_proj.weight"] = (T, T)
    keys[f"{r}.attn.out_proj.bias"] = (T,)
    for ln in ("ln_1", "ln_2"):
        keys[f"{r}.{ln}.weight"] = (T,)
        keys[f"{r}.{ln}.bias"] = (T,)
    keys[f"{r}.mlp.c_fc.weight"] = (4 * T, T)
    keys[f"{r}.mlp.c_fc.bias"] = (4 * T,)
    keys[f"{r}.mlp.c_proj.weight"] = (T, 4 * T)
    keys[f"{r}.mlp.c_proj.bias"] = (T,)
    keys[f"{p}.ln_final.weight"] = (T,)
    keys[f"{p}.ln_final.bias"] = (T,)
    keys[f"{p}.text_projection"] = (T, E)
    keys[f"{p}.logit_scale"] = ()


def lingunet(keys, p, out):
    """CLIPLingUNetLat with 2048 -> 32 W: its own CLIP, the decoder, the language."""
    c = 32 * W
    clip_visual(keys, f"{p}.clip_rn50.visual")
    clip_text(keys, f"{p}.clip_rn50")
    for i, width in enumerate((c // 2, c // 4, c // 8), 1):
        keys[f"{p}.lang_proj{i}.weight"] = (width, E)
        keys[f"{p}.lang_proj{i}.bias"] = (width,)
    conv(keys, f"{p}.conv1.0", c, c // 2, 3)
    for i, (cin, cout) in enumerate(((c, c // 4), (c // 2, c // 8), (c // 4, c // 16)), 1):
        d = f"{p}.up{i}.conv.double_conv"
        conv(keys, f"{d}.0", cin, cin // 2, 3, bias=True)
        batchnorm(keys, f"{d}.1", cin // 2)
        conv(keys, f"{d}.3", cin // 2, cout, 3, bias=True)
        batchnorm(keys, f"{d}.4", cout)
    fusions = [(c // 4 + 16 * W, c // 4), (c // 8 + 8 * W, c // 8), (c // 16 + 4 * W, c // 16),
               (3 * W, W), (W // 2 + W, W // 2), (W // 4 + W // 2, W // 4)]
    for i, (cin, cout) in enumerate(fusions, 1):
        conv(keys, f"{p}.lat_fusion{i}.conv.1", cin, cout, 1)
    for i, (cin, width) in enumerate(((2 * W, W), (W, W // 2), (W // 2, W // 4)), 1):
        stage(keys, f"{p}.layer{i}", cin, width)
    conv(keys, f"{p}.conv2.0", W // 4, out, 1, bias=True)


def official_shapes() -> dict[str, tuple[int, ...]]:
    keys: dict[str, tuple[int, ...]] = {}
    resnet45(keys, "attention.attn_stream_one", 1)
    lingunet(keys, "attention.attn_stream_two", 1)
    for net in ("key", "query"):
        resnet45(keys, f"transport.{net}_stream_one", DIM)
        lingunet(keys, f"transport.{net}_stream_two", DIM)
        conv(keys, f"transport.fusion_{net}.conv.1", 2 * DIM, DIM, 1)
    return keys


def official_state(seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    state = {}
    for name, shape in official_shapes().items():
        if name.endswith("num_batches_tracked"):
            state[name] = torch.tensor(7)
        elif name.endswith("running_var"):
            state[name] = torch.rand(shape, generator=g) + 0.5
        elif ".clip_rn50." in name:  # OpenAI's CLIP, as the official code holds it
            state[name] = (torch.randn(shape, generator=g) * 0.05).half()
        else:
            state[name] = torch.randn(shape, generator=g) * 0.05
    return state


def write_checkpoint(path, state):
    # a Lightning checkpoint's layout: the module's state_dict under "state_dict"
    torch.save({"epoch": 3, "global_step": 1000, "state_dict": state}, path)
    return path


def observation() -> Observation:
    rgb = np.full((SIZE, SIZE, 3), 90, np.uint8)
    mask = np.zeros((SIZE, SIZE), bool)
    mask[20:44, 16:40] = True
    rgb[mask] = (200, 60, 60)
    depth = np.where(mask, 0.99, 1.0).astype(np.float32)
    return Observation(rgb=rgb, depth=depth, mask=mask, camera=Camera(width=SIZE, height=SIZE),
                       instruction="Fold the cloth in half, from the left to the right.",
                       task="half", step_index=0)


# -- the tests ---------------------------------------------------------------------------


def test_an_official_checkpoint_loads_and_acts(tmp_path):
    state = official_state()
    path = write_checkpoint(tmp_path / "steps=1000.ckpt", state)
    policy = CLIPortMethod().load_official(path, asdict(CONFIG), seed=0)
    ours = policy.model.state_dict()
    # one to one where the names are the official ones
    for name in ("attention.attn_stream_one.layer5.0.conv2.weight",
                 "transport.query_stream_two.up2.conv.double_conv.4.running_var",
                 "transport.fusion_key.conv.1.weight",
                 "transport.key_stream_two.clip_rn50.visual.layer3.0.bn2.running_mean"):
        assert torch.equal(ours[name], state[name].float()), name
    # the attention's CLIP text half is our text tower
    text = "attention.attn_stream_two.clip_rn50.transformer.resblocks.0.attn.in_proj_weight"
    assert torch.equal(ours["text.text.transformer.resblocks.0.attn.in_proj_weight"],
                       state[text].float())
    assert torch.equal(ours["text.text.text_projection"],
                       state["attention.attn_stream_two.clip_rn50.text_projection"].float())
    action = policy.act(observation())
    (u, v), (pu, pv) = action.right.pick, action.right.place
    assert 0 <= u < SIZE and 0 <= v < SIZE and 0 <= pu < SIZE and 0 <= pv < SIZE


def test_loading_reads_no_clip_file_first(tmp_path):
    """The checkpoint brings every CLIP weight, so `vision_model` (the hub id in `paper`)
    is not read before it: here it names no file at all."""
    path = write_checkpoint(tmp_path / "last.ckpt", official_state())
    config = replace(CONFIG, vision_model=str(tmp_path / "absent"))
    policy = CLIPortMethod().load_official(path, asdict(config), seed=0)
    assert policy.act(observation()).right is not None


def test_the_mapping_covers_every_weight_of_ours():
    """Every tensor of our model comes from the file; only the documented ones are dropped."""
    from baselines.cliport.learner import build_model
    from baselines.cliport.official import NAMES
    from baselines.common.official_weights import mapping_rows

    model = build_model(CONFIG, 0, True)
    rows = mapping_rows(NAMES, model, official_state())
    assert "?" not in {ours for _, ours in rows}
    assert {ours for _, ours in rows} == set(model.state_dict())


def test_a_wrong_key_is_refused_in_one_line(tmp_path):
    state = official_state()
    state["attention.attn_stream_one.layer11.0.conv1.weight"] = torch.zeros(1)
    path = write_checkpoint(tmp_path / "wrong.ckpt", state)
    with pytest.raises(OfficialWeightsError) as error:
        CLIPortMethod().load_official(path, asdict(CONFIG), seed=0)
    message = str(error.value)
    assert "attention.attn_stream_one.layer11.0.conv1.weight" in message
    assert "unexpected" in message and "\n" not in message


def test_a_missing_key_is_refused_in_one_line(tmp_path):
    state = official_state()
    del state["transport.query_stream_one.conv2.1.conv3.weight"]
    path = write_checkpoint(tmp_path / "missing.ckpt", state)
    with pytest.raises(OfficialWeightsError) as error:
        CLIPortMethod().load_official(path, asdict(CONFIG), seed=0)
    message = str(error.value)
    assert "transport.query_stream_one.conv2.1.conv3.weight" in message
    assert "missing" in message and "\n" not in message


def test_our_architecture_takes_no_official_weights(tmp_path):
    path = write_checkpoint(tmp_path / "any.ckpt", official_state())
    with pytest.raises(OfficialWeightsError, match="architecture 'official'"):
        CLIPortMethod().load_official(path, asdict(PRESETS["tiny"]), seed=0)


def test_real_clip_weights_come_from_a_directory(tmp_path):
    """`vision_model` as a directory holding open_clip's file (OpenAI's names, both
    halves): the loading code `paper` runs with the hub id, on a CLIP the test writes."""
    from safetensors.torch import save_file

    full = official_state(seed=1)
    prefix = "attention.attn_stream_two.clip_rn50."
    clip = {k[len(prefix):]: v.float().contiguous() for k, v in full.items()
            if k.startswith(prefix)}
    save_file(clip, str(tmp_path / "open_clip_model.safetensors"))
    config = replace(CONFIG, vision_model=str(tmp_path))
    policy = CLIPortMethod().build(asdict(config), seed=0)
    ours = policy.model.state_dict()
    for net in ("attention.attn_stream_two", "transport.key_stream_two",
                "transport.query_stream_two"):
        assert torch.equal(ours[f"{net}.clip_rn50.visual.layer2.0.conv3.weight"],
                           clip["visual.layer2.0.conv3.weight"])
    assert torch.equal(ours["text.text.ln_final.weight"], clip["ln_final.weight"])
    clip["visual.layer9.0.conv1.weight"] = torch.zeros(1)
    save_file(clip, str(tmp_path / "open_clip_model.safetensors"))
    with pytest.raises(ValueError, match=r"visual\.layer9\.0\.conv1\.weight"):
        CLIPortMethod().build(asdict(config), seed=0)


def test_offline_paper_is_paper_with_random_clip_and_a_bundled_tokenizer():
    paper, offline = PRESETS["paper"], offline_paper()
    assert offline.vision_model == "" and offline.text_tokenizer == MINILM
    assert replace(offline, vision_model=paper.vision_model,
                   text_tokenizer=paper.text_tokenizer) == paper
    assert (paper.architecture, paper.n_rotations, paper.crop_size, paper.lr) == (
        "official", 36, 64, 1e-4)
