"""The core of MoLaM's task engine (engine/tasks.py): the frozen motion tokenizer and the
language model, motions coded and decoded, each task's prompt generated under the motion
grammar, token counts and times recorded per call. The tasks themselves are the
subclasses' (batch_tasks.py, tasks.py)."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Self

import numpy as np

from services.motionlm.engine.language import templates
from services.motionlm.engine.language.backbone import LanguageModel
from services.motionlm.engine.language.bundle import LANGUAGE_DIR, TOKENIZER_DIR, read_bundle_info
from services.motionlm.engine.language.generation import (
    Budget,
    Generation,
    MotionTextGenerator,
)
from services.motionlm.engine.language.motion_grammar import OutputSpec
from services.motionlm.engine.language.sequence import (
    ParsedMotion,
    motion_length,
    motion_text,
    split_segments,
)
from services.motionlm.engine.language.templates import Dialogue
from services.motionlm.engine.language.vocabulary import MOTION_START
from services.motionlm.engine.task_io import CallRecord, GenerationOptions, MotionCodec, TokenCounts
from shared.domain_errors import InvalidInput

FPS = 30
NO_ROOM_FOR_EDIT = "the motion and the command leave no room in the context for the edit"


class TaskCore:
    """The motion tokenizer (`codec`) and the language model, and what every task does with
    them: motions to codes and back, prompts, and the generations."""

    def __init__(
        self,
        codec: MotionCodec,
        lm: LanguageModel,
        *,
        min_steps: int = 8,
        max_steps: int = 75,
        max_input_steps: int = 75,
        info: Mapping[str, Any] | None = None,
    ) -> None:
        """`min_steps` / `max_steps`: a generated motion's bounds when no duration is asked
        (8 and 75 steps: about 1 s and 10 s); `max_input_steps`: the longest motion shown."""
        vocab = lm.vocabulary
        if (codec.config.codebook_size, codec.config.depth) != (vocab.codebook_size, vocab.depth):
            raise InvalidInput(
                f"the tokenizer's K={codec.config.codebook_size}, D={codec.config.depth} "
                f"differ from the language model's K={vocab.codebook_size}, D={vocab.depth}"
            )
        self.codec, self.lm, self.vocab = codec, lm, vocab
        self.downsample = int(codec.config.downsample)
        if not 1 <= min_steps <= max_steps or max_input_steps < 1:
            raise InvalidInput(f"bad step bounds {min_steps}, {max_steps}, {max_input_steps}")
        self.min_steps, self.max_steps = min_steps, max_steps
        self.max_input_steps = max_input_steps
        self.format = lm.format
        self.instruct = lm.format_name == "chat"
        self.generator = MotionTextGenerator(lm.model.eval(), vocab, len(lm.tokenizer))
        self._info = dict(info or {})

    @classmethod
    def load(cls, folder: Path, device: str = "cpu", **kwargs: Any) -> Self:
        """A trained bundle (language/bundle.py): tokenizer/ and language/ in `folder`."""
        from services.motionlm.engine.tokenizer import MotionTokenizer

        folder = Path(folder)
        codec = MotionTokenizer.load(folder / TOKENIZER_DIR, device)
        lm = LanguageModel.load(folder / LANGUAGE_DIR)
        lm.model.to(device)
        return cls(codec, lm, info=read_bundle_info(folder), **kwargs)

    # -- what the service asks before queueing ----------------------------------------------

    def info(self) -> dict[str, Any]:
        config = self.lm.model.config
        return {
            **self._info,
            "backbone": self.lm.base,
            "model_type": getattr(config, "model_type", ""),
            "parameters": sum(p.numel() for p in self.lm.model.parameters()),
            "prompt_format": self.lm.format_name,
            "codebook_size": self.vocab.codebook_size,
            "depth": self.vocab.depth,
            "downsample": self.downsample,
            "fps": FPS,
            "max_steps": self.max_steps,
            "context": self.generator.context,
        }

    def count_text_tokens(self, text: str) -> int:
        return len(self.lm.tokenizer(text, add_special_tokens=False)["input_ids"])

    def count_motion_tokens(self, frames: int, persons: int) -> int:
        steps = min(-(-frames // self.downsample), self.max_input_steps)
        return motion_length(steps, self.vocab.depth, persons)

    def steps_for(self, duration_s: float) -> int:
        steps = round(duration_s * FPS / self.downsample)
        if not 1 <= steps <= self.max_steps:
            longest = self.max_steps * self.downsample / FPS
            raise InvalidInput(
                f"duration {duration_s} s is outside (0, {longest:g}] s", field="duration_s"
            )
        return steps

    def token_text(self, token_id: int) -> str:
        """The text of one generated token ('' for motion tokens), for streaming."""
        if self.vocab.is_motion(token_id):
            return ""
        return str(self.lm.tokenizer.decode([token_id], skip_special_tokens=True))

    # -- motions <-> codes and the generations ----------------------------------------------

    def _encode(self, motion: np.ndarray, call: CallRecord, keep: str = "first") -> np.ndarray:
        """Codes (P, L, D) of a (T, P, 262) motion, its first (or last) max_input_steps."""
        t0 = time.monotonic()
        codes = self.codec.encode_pair(motion).cpu().numpy().astype(np.int64)
        call.encode_s += time.monotonic() - t0
        n = self.max_input_steps
        return codes[:, -n:] if keep == "last" else codes[:, :n]

    def _decode(self, codes: np.ndarray, call: CallRecord) -> np.ndarray:
        t0 = time.monotonic()
        features = self.codec.decode_pair(codes).cpu().numpy().astype(np.float32)
        call.decode_s += time.monotonic() - t0
        return features

    def _text(self, codes: np.ndarray) -> str:
        return motion_text(codes, self.vocab)

    def _generate(
        self,
        dialogue: Dialogue,
        spec: OutputSpec,
        options: GenerationOptions,
        call: CallRecord,
        prefix: str = "",
    ) -> Generation:
        prompt = self.format.prompt(dialogue, prefix)
        deadline = options.deadline_s
        if deadline is not None:  # one deadline for the whole call, not each generation
            deadline = max(deadline - (time.monotonic() - call.started), 1e-6)
        gen = self.generator.generate(
            prompt,
            spec,
            self.format.stop_ids,
            sampling=options.sampling,
            budget=Budget(options.max_new_tokens, deadline),
            on_token=options.on_token,
            cancel=options.cancel,
        )
        motion = sum(self.vocab.is_motion(t) for t in gen.token_ids)
        call.tokens = call.tokens + TokenCounts(len(prompt), len(gen.token_ids), motion)
        call.generate_s += gen.seconds
        return gen

    def _motion_answer(
        self,
        dialogue: Dialogue,
        persons: int,
        steps: tuple[int, int],
        options: GenerationOptions,
        call: CallRecord,
        prefix: str = MOTION_START,
    ) -> ParsedMotion:
        """The motion the model writes after `prefix` (which ends with the motion start)."""
        spec = OutputSpec(
            persons, steps[0], steps[1], text=False, in_motion=True, stop_after_motions=True
        )
        gen = self._generate(dialogue, spec, options, call, prefix=prefix)
        segments, _ = split_segments([self.vocab.motion_start, *gen.token_ids], self.vocab)
        motions = [s for s in segments if isinstance(s, ParsedMotion)]
        if not motions or motions[0].steps == 0:
            raise InvalidInput("the model wrote no motion")  # unreachable under the grammar
        return motions[0]

    def _words(self, ids: Sequence[int]) -> str:
        kept = [t for t in ids if t not in self.format.stop_ids]
        return str(self.lm.tokenizer.decode(kept, skip_special_tokens=True)).strip()

    def _caption_options(
        self,
        shown: Sequence[str],
        commands: Sequence[str],
        longest_steps: int,
        options: GenerationOptions,
        scene: str,
    ) -> GenerationOptions:
        """`options` for the caption an edit writes first (D.10), its tokens capped so that
        the edit's prompt, which holds the caption, leaves room in the context for an edited
        motion of `longest_steps` steps (`_fitted_caption` trims what re-tokenizes longer)."""
        longest_prompt = max(
            self._edit_prompt_length(s, "", c, scene) for s, c in zip(shown, commands, strict=True)
        )
        room = self.generator.context - longest_prompt - self._edit_answer_length(longest_steps)
        if room < 1:
            raise InvalidInput(NO_ROOM_FOR_EDIT, field="command")
        return replace(options, max_new_tokens=min(options.max_new_tokens, room))

    def _fitted_caption(
        self, caption: str, shown: str, command: str, steps: int, scene: str
    ) -> str:
        """`caption`, its last tokens cut while the edit's prompt would leave no room for a
        motion of `steps` steps: a caption's text can take more tokens inside the prompt
        than the model wrote."""
        answer = self._edit_answer_length(steps)
        for _ in range(8):
            over = self._edit_prompt_length(shown, caption, command, scene) + answer
            over -= self.generator.context
            if over <= 0:
                return caption
            ids = self.lm.tokenizer(caption, add_special_tokens=False)["input_ids"]
            caption = str(self.lm.tokenizer.decode(ids[: max(len(ids) - over, 0)])).strip()
        raise InvalidInput(NO_ROOM_FOR_EDIT, field="command")

    def _edit_prompt_length(self, shown: str, caption: str, command: str, scene: str) -> int:
        dialogue = templates.editing(shown, caption, command, None, scene=scene)
        return len(self.format.prompt(dialogue, templates.EDIT_ANSWER + MOTION_START))

    def _edit_answer_length(self, steps: int) -> int:
        return motion_length(steps, self.vocab.depth, 2) + 1  # and the stop token

    def _text_answer(self, dialogue: Dialogue, options: GenerationOptions, call: CallRecord) -> str:
        gen = self._generate(dialogue, OutputSpec(text=True, max_motions=0), options, call)
        return self._words(gen.token_ids)

    def _free_steps(self, duration_s: float | None) -> tuple[int, int]:
        if duration_s is not None:
            steps = self.steps_for(duration_s)
            return steps, steps
        return self.min_steps, self.max_steps
