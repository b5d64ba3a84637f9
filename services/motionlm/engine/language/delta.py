"""A trained language model as a delta against its backbone: the LoRA adapters (D.8) and the
embedding rows of the added tokens only, a few MB instead of the whole merged model
(about 540 MB for SmolLM2-135M), so a trained model can ship in git beside the code.

    language/delta.safetensors  the peft LoRA tensors and `new_rows.embed` (rows base_rows..
                                of the embedding table, the six motion tokens and the K
                                codes; `new_rows.head` too where the head is not tied)
    language/delta.json         the base ('packaged' or a folder) and its identity (the GGUF
                                file's name and size, or the weight files' sizes and sha256),
                                base_rows, the LoRA settings, the format

Training in this form keeps the base's own rows frozen: a gradient hook zeroes the rows
below base_rows, so AdamW (without weight decay on the table) never moves them, and the
tied head's text rows stay the backbone's. Loading rebuilds the base, adds the tokens,
writes the rows, applies the adapters and merges them; a base whose identity differs from
the recorded one is refused (BaseMismatch), since the adapters only fit their own weights.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from services.motionlm.engine.language.adapters import LoraSettings, add_lora, is_lora, merged
from services.motionlm.engine.language.base_weights import PACKAGED, load_folder, resolve_base
from services.motionlm.engine.language.vocabulary import MotionVocabulary, VocabularyConfig
from shared.domain_errors import Conflict, InvalidInput
from shared.file_digest import file_sha256

DELTA_TENSORS = "delta.safetensors"
DELTA_FILE = "delta.json"
EMBED_ROWS, HEAD_ROWS = "new_rows.embed", "new_rows.head"


class BaseMismatch(Conflict):
    """The backbone found is not the one the delta was trained on."""


def base_identity(base: str) -> dict[str, Any]:
    """What names `base`'s weights: the packaged GGUF's file name and size, or each weight
    file of a transformers folder with its size and sha256."""
    if base == PACKAGED:
        from shared.llm_weights import packaged_gguf

        gguf = packaged_gguf()
        return {"gguf": gguf.name, "bytes": gguf.stat().st_size}
    folder = resolve_base(base)
    files = sorted(folder.glob("*.safetensors")) or sorted(folder.glob("*.bin"))
    return {f.name: {"bytes": f.stat().st_size, "sha256": file_sha256(f)} for f in files}


def _tables(model: Any) -> list[torch.nn.Parameter]:
    """The embedding table, and the head's when it is not tied to it."""
    tables = [model.get_input_embeddings().weight]
    head = model.get_output_embeddings()
    if head is not None and head.weight is not tables[0]:
        tables.append(head.weight)
    return tables


def train_new_rows_only(model: Any, base_rows: int) -> list[torch.nn.Parameter]:
    """Make the embedding table (and an untied head) trainable in its rows >= base_rows
    only: a hook zeroes the gradient of the backbone's own rows."""
    tables = _tables(model)
    for table in tables:
        keep = torch.zeros(table.shape[0], 1, dtype=table.dtype)
        keep[base_rows:] = 1.0
        table.requires_grad_(True)
        table.register_hook(lambda grad, keep=keep: grad * keep.to(grad.device, grad.dtype))
    return tables


@dataclass
class DeltaModel:
    """What a delta folder rebuilds: the model (merged or still wrapped), its tokenizer and
    vocabulary, and the delta's base, base rows and prompt format."""

    model: Any
    tokenizer: Any
    vocabulary: MotionVocabulary
    format_name: str
    base: str
    base_rows: int


def save_delta(lm: Any, folder: Path) -> None:
    """The adapters and new rows of a LoRA-wrapped LanguageModel `lm` (.model, .base,
    .base_rows, .vocabulary, .format_name), trained in the delta form."""
    from peft import get_peft_model_state_dict
    from safetensors.torch import save_file

    if not is_lora(lm.model) or lm.base_rows is None:
        raise InvalidInput("only a LoRA model over a known base can be saved as a delta")
    tensors = {
        k: v.detach().float().contiguous()
        for k, v in get_peft_model_state_dict(lm.model, save_embedding_layers=False).items()
    }
    tables = _tables(lm.model)
    for name, table in zip((EMBED_ROWS, HEAD_ROWS), tables, strict=False):
        tensors[name] = table[lm.base_rows :].detach().float().contiguous()
    config = lm.model.peft_config["default"]
    settings = LoraSettings(
        int(config.r),
        int(config.lora_alpha),
        float(config.lora_dropout),
        tuple(sorted(config.target_modules)),
        train_embeddings=False,
    )
    save_file(tensors, str(folder / DELTA_TENSORS))
    meta = {
        "base": lm.base,
        "base_identity": base_identity(lm.base),
        "base_rows": lm.base_rows,
        "rows": int(tables[0].shape[0]),
        "vocabulary": asdict(lm.vocabulary.config),
        "lora": asdict(settings),
        "format": lm.format_name,
    }
    (folder / DELTA_FILE).write_text(json.dumps(meta, indent=2))


def load_delta(folder: Path, dtype: torch.dtype = torch.float32, merge: bool = True) -> DeltaModel:
    """The model of a delta folder: merged for inference, or (merge False) still
    wrapped with its adapters, trainable, to go on training them (stage 3 after stage 2)."""
    from peft import set_peft_model_state_dict
    from safetensors.torch import load_file

    folder = Path(folder)
    meta = json.loads((folder / DELTA_FILE).read_text())
    base = str(meta["base"])
    found = base_identity(base)
    if found != meta["base_identity"]:
        raise BaseMismatch(
            f"{folder} is a delta against {base!r} = {meta['base_identity']}, "
            f"but that base is now {found}; train again or restore the base"
        )
    model, tokenizer = load_folder(resolve_base(base), dtype)
    base_rows = int(meta["base_rows"])
    if model.get_input_embeddings().weight.shape[0] != base_rows:
        raise BaseMismatch(f"{base!r} has not the {base_rows} rows the delta extends")
    vocabulary = MotionVocabulary.extend(tokenizer, VocabularyConfig(**meta["vocabulary"]))
    model.resize_token_embeddings(len(tokenizer), mean_resizing=False)
    tensors = load_file(str(folder / DELTA_TENSORS))
    with torch.no_grad():
        for name, table in zip((EMBED_ROWS, HEAD_ROWS), _tables(model), strict=False):
            table[base_rows:] = tensors.pop(name).to(table.dtype)
    lora = meta["lora"]
    settings = LoraSettings(**{**lora, "targets": tuple(lora["targets"])})
    wrapped = add_lora(model, settings)
    result = set_peft_model_state_dict(wrapped, {k: v.to(dtype) for k, v in tensors.items()})
    unexpected = list(getattr(result, "unexpected_keys", None) or [])
    if unexpected:
        raise InvalidInput(f"{folder}: delta tensors that fit no adapter: {unexpected[:3]}")
    model = merged(wrapped).eval() if merge else wrapped
    return DeltaModel(model, tokenizer, vocabulary, str(meta["format"]), base, base_rows)
