"""How a checkpoint of the official CLIPort code names our `paper` model's weights
(baselines/common/official_weights.py; docs/cliport.md, "Official weights").

The official agent is a PyTorch Lightning module whose `attention` and `transport` hold
the networks; its checkpoint's `state_dict` names every weight under them
(`attention.attn_stream_one.layer1.0.conv1.weight`, ...). Our `architecture: "official"`
model (baselines/cliport/paper_model.py) carries the same module names, so the networks
map one to one. Each of the three semantic streams holds a whole CLIP RN50
(`clip_rn50`): its visual half maps to that network's own copy; the text half of the
attention's copy becomes our one text tower, and the two other copies of it are dropped
(frozen, identical, with no normalisation statistics); the attention pool and the logit
scale are dropped (CLIPort never uses them). The file's CLIP weights are float16 (OpenAI's
`convert_weights`); they load as our float32, and `clip_precision` halves them on a GPU.
"""

from __future__ import annotations

from torch import nn

from baselines.cliport.config import CLIPortConfig
from baselines.common.official_weights import OfficialNames, OfficialWeightsError

TEXT = (r"(transformer\..*|token_embedding\.weight|positional_embedding|ln_final\..*"
        r"|text_projection)")

NAMES = OfficialNames(
    rules=(
        (rf"attention\.attn_stream_two\.clip_rn50\.{TEXT}", r"text.text.\1"),
        (r"((?:attention|transport)\..*)", r"\1"),
    ),
    ignored=(
        (rf"transport\.(?:key|query)_stream_two\.clip_rn50\.{TEXT}",
         "the key's and query's copies of CLIP's frozen text half, identical to the "
         "attention's"),
        (r".*\.clip_rn50\.visual\.attnpool\..*",
         "CLIP's attention pool: CLIPort's `prepool_im` stops before it"),
        (r".*\.clip_rn50\.logit_scale", "CLIP's image-text logit scale, unused by CLIPort"),
    ),
)


def official_names(config: CLIPortConfig, model: nn.Module) -> OfficialNames:
    """The names for a `paper`-architecture model; our own architecture has no official
    counterpart, which is said in one line."""
    if config.architecture != "official":
        raise OfficialWeightsError(
            "official CLIPort weights fit architecture 'official' (the `paper` preset), not "
            f"{config.architecture!r}; use --method-preset paper")
    return NAMES
