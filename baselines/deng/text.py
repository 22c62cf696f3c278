"""The text tower: CLIP's text encoder by Hugging Face id or local directory (`paper`), the
bundled offline MiniLM (`small`), or a random CLIP text tower from a config (tests).

Per-token last hidden states become the text tokens, as Deng et al. took CLIP's per-token
embeddings. The wrapper that tokenises, masks and caches a frozen tower's outputs per
instruction is BiFold's (baselines/bifold/towers.py `TextEncoder`), reused, not copied.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator

from baselines.bifold.towers import TextEncoder, resolve_source
from baselines.deng.config import DengConfig


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence transformers' report of the unused vision weights when the text tower is
    read out of a full CLIP checkpoint."""
    from transformers.utils import logging

    before, bars = logging.get_verbosity(), logging.is_progress_bar_enabled()
    logging.set_verbosity_error()
    logging.disable_progress_bar()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        logging.set_verbosity(before)
        if bars:
            logging.enable_progress_bar()


def load_text_encoder(config: DengConfig) -> TextEncoder:
    """The tower named by `config.text_model`, wrapped: frozen (and cached) or trained."""
    from transformers import AutoConfig, AutoModel, AutoTokenizer, CLIPTextConfig, CLIPTextModel

    source = resolve_source(config.text_model)
    with _quiet():
        if not source:
            tower = CLIPTextModel(CLIPTextConfig(**config.text_config))
        elif AutoConfig.from_pretrained(source).model_type.startswith("clip"):
            tower = CLIPTextModel.from_pretrained(source)
        else:
            tower = AutoModel.from_pretrained(source)
        tokenizer = AutoTokenizer.from_pretrained(resolve_source(config.text_tokenizer)
                                                  or source)
    frozen = config.text_train == "frozen"
    tower.requires_grad_(not frozen)
    return TextEncoder(tower, tokenizer, config.text_max_length, frozen=frozen)
