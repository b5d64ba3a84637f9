"""The tasks of MoLaM for many inputs at once, for evaluation (hundreds of generations):
the same prompts and grammars as the one-input tasks (tasks.py), decoded `batch_size`
rows together (language/batch_generation.py), one TaskResult per input.

Batch calls do not stream (`options.on_token` is not called); `cancel` and the deadline
(from the start of the whole call) are checked before every forward. Each result's
`generate_s` is its share of the batch's decoding time, so the times add up.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Literal

import numpy as np

from services.motionlm.engine.language import templates
from services.motionlm.engine.language.batch_generation import generate_batch
from services.motionlm.engine.language.generation import Budget, Generation
from services.motionlm.engine.language.motion_grammar import OutputSpec
from services.motionlm.engine.language.sequence import ParsedMotion, split_segments
from services.motionlm.engine.language.templates import Dialogue
from services.motionlm.engine.language.vocabulary import MOTION_START
from services.motionlm.engine.task_core import TaskCore
from services.motionlm.engine.task_io import (
    CallRecord,
    GenerationOptions,
    TaskResult,
    TokenCounts,
    checked_motion,
)
from shared.domain_errors import InvalidInput

BATCH_SIZE = 32  # rows decoded together; past ~32 a CPU forward stops being memory-bound


class BatchTasks(TaskCore):
    """text_to_motion_batch, motion_to_text_batch, react_batch, predict_batch, edit_batch."""

    batch_size: int = BATCH_SIZE

    def _generate_rows(
        self,
        dialogues: Sequence[Dialogue],
        specs: Sequence[OutputSpec],
        options: GenerationOptions,
        calls: Sequence[CallRecord],
        prefix: str = "",
    ) -> list[Generation]:
        started = min(c.started for c in calls)
        out: list[Generation] = []
        for lo in range(0, len(dialogues), self.batch_size):
            hi = lo + self.batch_size
            prompts = [self.format.prompt(d, prefix) for d in dialogues[lo:hi]]
            deadline = options.deadline_s
            if deadline is not None:
                deadline = max(deadline - (time.monotonic() - started), 1e-6)
            gens = generate_batch(
                self.generator,
                prompts,
                specs[lo:hi],
                self.format.stop_ids,
                sampling=options.sampling,
                budget=Budget(options.max_new_tokens, deadline),
                cancel=options.cancel,
            )
            for gen, prompt, call in zip(gens, prompts, calls[lo:hi], strict=True):
                motion = sum(self.vocab.is_motion(t) for t in gen.token_ids)
                call.tokens = call.tokens + TokenCounts(len(prompt), len(gen.token_ids), motion)
                call.generate_s += gen.seconds / len(gens)
            out.extend(gens)
        return out

    def _motion_answers(
        self,
        dialogues: Sequence[Dialogue],
        persons: int,
        steps: Sequence[tuple[int, int]],
        options: GenerationOptions,
        calls: Sequence[CallRecord],
        prefix: str = MOTION_START,
    ) -> list[ParsedMotion]:
        specs = [
            OutputSpec(persons, low, high, text=False, in_motion=True, stop_after_motions=True)
            for low, high in steps
        ]
        answers: list[ParsedMotion] = []
        for gen in self._generate_rows(dialogues, specs, options, calls, prefix):
            segments, _ = split_segments([self.vocab.motion_start, *gen.token_ids], self.vocab)
            motions = [s for s in segments if isinstance(s, ParsedMotion) and s.steps]
            if not motions:
                raise InvalidInput("the model wrote no motion")  # unreachable under the grammar
            answers.append(motions[0])
        return answers

    def _text_answers(
        self, dialogues: Sequence[Dialogue], options: GenerationOptions, calls: Sequence[CallRecord]
    ) -> list[str]:
        specs = [OutputSpec(text=True, max_motions=0)] * len(dialogues)
        return [
            self._words(g.token_ids) for g in self._generate_rows(dialogues, specs, options, calls)
        ]

    def _encoded(
        self, motions: Sequence[np.ndarray], calls: Sequence[CallRecord], **kw: str
    ) -> list[np.ndarray]:
        return [self._encode(m, c, **kw) for m, c in zip(motions, calls, strict=True)]

    def text_to_motion_batch(
        self,
        captions: Sequence[str],
        duration_s: float | None = None,
        options: GenerationOptions | None = None,
    ) -> list[TaskResult]:
        """`text_to_motion` for each caption."""
        options, calls = options or GenerationOptions(), [CallRecord() for _ in captions]
        if not captions:
            return []
        dialogues = [templates.text_to_motion(c, None, instruct=self.instruct) for c in captions]
        steps = [self._free_steps(duration_s)] * len(captions)
        parsed = self._motion_answers(dialogues, 2, steps, options, calls)
        return [
            c.result("", [self._decode(p.codes, c)]) for p, c in zip(parsed, calls, strict=True)
        ]

    def motion_to_text_batch(
        self, motions: Sequence[np.ndarray], options: GenerationOptions | None = None
    ) -> list[TaskResult]:
        """`motion_to_text` for each two-person motion."""
        options, calls = options or GenerationOptions(), [CallRecord() for _ in motions]
        if not motions:
            return []
        codes = self._encoded([checked_motion(m, "motion") for m in motions], calls)
        dialogues = [
            templates.motion_to_text(self._text(c), None, instruct=self.instruct) for c in codes
        ]
        texts = self._text_answers(dialogues, options, calls)
        return [c.result(t, []) for t, c in zip(texts, calls, strict=True)]

    def react_batch(
        self,
        actor_motions: Sequence[np.ndarray],
        actor: Literal["a", "b"] = "a",
        captions: Sequence[str | None] | None = None,
        options: GenerationOptions | None = None,
    ) -> list[TaskResult]:
        """`react` for each actor's motion (T, 262), each partner as long as its action."""
        options, calls = options or GenerationOptions(), [CallRecord() for _ in actor_motions]
        if not actor_motions:
            return []
        ones = []
        for m in actor_motions:
            one = np.asarray(m, dtype=np.float32)
            ones.append(checked_motion(one[:, None] if one.ndim == 2 else one, "actor_motion", 1))
        codes = self._encoded(ones, calls)
        texts = captions if captions is not None else [None] * len(ones)
        dialogues = [
            templates.reaction(self._text(c), None, instruct=self.instruct, caption=t)
            for c, t in zip(codes, texts, strict=True)
        ]
        steps = [(c.shape[1], c.shape[1]) for c in codes]
        parsed = self._motion_answers(dialogues, 1, steps, options, calls)
        results = []
        for one, p, call in zip(ones, parsed, calls, strict=True):
            partner = self._decode(p.codes, call)[:, 0]
            n = min(len(one), len(partner))
            pair = [one[:n, 0], partner[:n]] if actor == "a" else [partner[:n], one[:n, 0]]
            results.append(call.result("", [np.stack(pair, axis=1)]))
        return results

    def predict_batch(
        self,
        prefixes: Sequence[np.ndarray],
        duration_s: float | None = None,
        options: GenerationOptions | None = None,
    ) -> list[TaskResult]:
        """`predict` for each prefix: the given frames and their continuation."""
        options, calls = options or GenerationOptions(), [CallRecord() for _ in prefixes]
        if not prefixes:
            return []
        checked = [checked_motion(p, "prefix") for p in prefixes]
        codes = self._encoded(checked, calls, keep="last")
        steps = [
            self._free_steps(duration_s)
            if duration_s is not None
            else (min(3 * c.shape[1], self.max_steps),) * 2
            for c in codes
        ]
        dialogues = [
            templates.prediction(self._text(c), None, instruct=self.instruct, rng=None)
            for c in codes
        ]
        parsed = self._motion_answers(dialogues, 2, steps, options, calls)
        results = []
        for prefix, c, p, call in zip(checked, codes, parsed, calls, strict=True):
            whole = self._decode(np.concatenate([c, p.codes], axis=1), call)
            tail = whole[c.shape[1] * self.downsample :]
            results.append(call.result("", [np.concatenate([prefix, tail])]))
        return results

    def edit_batch(
        self,
        motions: Sequence[np.ndarray],
        commands: Sequence[str],
        duration_s: float | None = None,
        options: GenerationOptions | None = None,
        *,
        scene: str = templates.EDIT_SCENE,
    ) -> list[TaskResult]:
        """`edit` for each (motion, command): every caption first, in one batch, then every
        edited motion in another."""
        if len(motions) != len(commands):
            raise InvalidInput(f"{len(motions)} motions and {len(commands)} commands")
        options, calls = options or GenerationOptions(), [CallRecord() for _ in motions]
        if not motions:
            return []
        codes = self._encoded([checked_motion(m, "motion") for m in motions], calls)
        shown = [self._text(c) for c in codes]
        steps = []
        for c in codes:
            n = c.shape[1]
            low, high = max(1, n // 2), min(self.max_steps, 2 * n)
            steps.append(self._free_steps(duration_s) if duration_s else (min(low, high), high))
        longest = max(high for _, high in steps)
        captioning = self._caption_options(shown, commands, longest, options, scene)
        openings = [templates.edit_opening(s, scene) for s in shown]
        captions = [
            self._fitted_caption(cap, s, cmd, longest, scene)
            for cap, s, cmd in zip(
                self._text_answers(openings, captioning, calls), shown, commands, strict=True
            )
        ]
        dialogues = [
            templates.editing(s, cap, cmd, None, scene=scene)
            for s, cap, cmd in zip(shown, captions, commands, strict=True)
        ]
        prefix = templates.EDIT_ANSWER + MOTION_START
        parsed = self._motion_answers(dialogues, 2, steps, options, calls, prefix)
        return [
            call.result(cap, [self._decode(p.codes, call)], caption=cap)
            for cap, p, call in zip(captions, parsed, calls, strict=True)
        ]
