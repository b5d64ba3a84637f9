"""MoLaM's tasks (sections 5.4-5.5, D.10) over the frozen motion tokenizer and the language
model: what the service calls.

    engine = MotionLanguageEngine.load(bundle_dir)
    result = engine.text_to_motion("two people shake hands", duration_s=4.0)
    result.motions[0]  # (120, 2, 262) raw features; result.tokens, result.timings

Every task is one or two grammar-constrained generations (language/generation.py) from the
prompt its training used: Table D.7's first paraphrase in the chat template for a model
that went through stage 3, Table D.6's plain prompt for one that stopped after stage 2.
A task that must answer with a motion starts the answer with <motion_token_start>, so the
model chooses codes and the motion's length only. Motions in and out are (T, P, 262) raw
features; a motion given to the model is cropped to `max_input_steps` (its first steps).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Literal

import numpy as np

from services.motionlm.engine.batch_tasks import BatchTasks
from services.motionlm.engine.data.corpus import MOTION_TAG
from services.motionlm.engine.language import templates
from services.motionlm.engine.language.motion_grammar import OutputSpec
from services.motionlm.engine.language.sequence import (
    ParsedMotion,
    split_segments,
)
from services.motionlm.engine.language.templates import Dialogue, Message
from services.motionlm.engine.language.vocabulary import MOTION_START
from services.motionlm.engine.task_io import (
    CallRecord,
    ChatTurn,
    GenerationOptions,
    MotionCodec,
    TaskResult,
    Timings,
    TokenCounts,
    checked_motion,
)
from shared.domain_errors import InvalidInput

__all__ = [
    "ChatTurn",
    "GenerationOptions",
    "MotionCodec",
    "MotionLanguageEngine",
    "TaskResult",
    "Timings",
    "TokenCounts",
]


class MotionLanguageEngine(BatchTasks):
    """The tasks of MoLaM over a motion tokenizer (`codec`) and a language model (the
    batch versions, for evaluation, from BatchTasks)."""

    # -- the tasks ----------------------------------------------------------------------

    def text_to_motion(
        self,
        caption: str,
        duration_s: float | None = None,
        options: GenerationOptions | None = None,
    ) -> TaskResult:
        """A two-person motion for `caption`, of `duration_s` seconds if given."""
        call, options = CallRecord(), options or GenerationOptions()
        dialogue = templates.text_to_motion(caption, None, instruct=self.instruct)
        parsed = self._motion_answer(dialogue, 2, self._free_steps(duration_s), options, call)
        return call.result("", [self._decode(parsed.codes, call)])

    def motion_to_text(
        self, motion: np.ndarray, options: GenerationOptions | None = None
    ) -> TaskResult:
        """A caption of a two-person motion (T, 2, 262)."""
        call, options = CallRecord(), options or GenerationOptions()
        codes = self._encode(checked_motion(motion, "motion"), call)
        dialogue = templates.motion_to_text(self._text(codes), None, instruct=self.instruct)
        return call.result(self._text_answer(dialogue, options, call), [])

    def react(
        self,
        actor_motion: np.ndarray,
        actor: Literal["a", "b"] = "a",
        caption: str | None = None,
        options: GenerationOptions | None = None,
    ) -> TaskResult:
        """The partner's reaction to one person's motion (T, 262), as long as the action;
        the result holds both, the actor in its slot (Table D.6's reaction generation)."""
        call, options = CallRecord(), options or GenerationOptions()
        one = np.asarray(actor_motion, dtype=np.float32)
        one = checked_motion(one[:, None] if one.ndim == 2 else one, "actor_motion", persons=1)
        codes = self._encode(one, call)
        steps = codes.shape[1]
        dialogue = templates.reaction(
            self._text(codes), None, instruct=self.instruct, caption=caption
        )
        parsed = self._motion_answer(dialogue, 1, (steps, steps), options, call)
        partner = self._decode(parsed.codes, call)[:, 0]
        n = min(len(one), len(partner))
        pair = [one[:n, 0], partner[:n]] if actor == "a" else [partner[:n], one[:n, 0]]
        return call.result("", [np.stack(pair, axis=1)])

    def predict(
        self,
        prefix: np.ndarray,
        duration_s: float | None = None,
        options: GenerationOptions | None = None,
    ) -> TaskResult:
        """The motion continued: the given frames and what follows (by default three times
        the given length, the 25% / 75% split of D.6; `duration_s`: the continuation's)."""
        call, options = CallRecord(), options or GenerationOptions()
        prefix = checked_motion(prefix, "prefix")
        codes = self._encode(prefix, call, keep="last")
        given = codes.shape[1]
        default = min(3 * given, self.max_steps)
        steps = self._free_steps(duration_s) if duration_s is not None else (default, default)
        dialogue = templates.prediction(self._text(codes), None, instruct=self.instruct, rng=None)
        parsed = self._motion_answer(dialogue, 2, steps, options, call)
        whole = self._decode(np.concatenate([codes, parsed.codes], axis=1), call)
        return call.result("", [np.concatenate([prefix, whole[given * self.downsample :]])])

    def edit(
        self,
        motion: np.ndarray,
        command: str,
        duration_s: float | None = None,
        options: GenerationOptions | None = None,
        *,
        scene: str = templates.EDIT_SCENE,
    ) -> TaskResult:
        """D.10's editing: the model captions the motion first (a chain of thought), then
        writes the edited motion for `command`; `caption` and `text` hold the caption. The
        prompts are the corpus' editing conversations': "{scene}, [motion]." then the
        command, the edit answered as "Sure, [motion]"."""
        call, options = CallRecord(), options or GenerationOptions()
        codes = self._encode(checked_motion(motion, "motion"), call)
        shown = self._text(codes)
        steps = codes.shape[1]
        low, high = max(1, steps // 2), min(self.max_steps, 2 * steps)
        bounds = self._free_steps(duration_s) if duration_s is not None else (min(low, high), high)
        captioning = self._caption_options([shown], [command], bounds[1], options, scene)
        caption = self._text_answer(templates.edit_opening(shown, scene), captioning, call)
        caption = self._fitted_caption(caption, shown, command, bounds[1], scene)
        dialogue = templates.editing(shown, caption, command, None, scene=scene)
        prefix = templates.EDIT_ANSWER + MOTION_START
        parsed = self._motion_answer(dialogue, 2, bounds, options, call, prefix)
        return call.result(caption, [self._decode(parsed.codes, call)], caption=caption)

    def reason(
        self,
        question: str,
        motion: np.ndarray | None = None,
        history: Sequence[ChatTurn] = (),
        motions: Mapping[str, np.ndarray] | None = None,
        options: GenerationOptions | None = None,
    ) -> TaskResult:
        """D.10's reasoning: an answer in text to `question` about `motion` after `history`
        (whose <motion:ID> refer to `motions`)."""
        call, options = CallRecord(), options or GenerationOptions()
        earlier = self._dialogue(history, motions or {}, call)
        shown = (
            None
            if motion is None
            else self._text(self._encode(checked_motion(motion, "motion"), call))
        )
        dialogue = templates.reasoning(earlier, question, shown)
        return call.result(self._text_answer(dialogue, options, call), [])

    def chat(
        self,
        history: Sequence[ChatTurn],
        motions: Mapping[str, np.ndarray] | None = None,
        options: GenerationOptions | None = None,
        *,
        max_motions: int = 2,
    ) -> TaskResult:
        """The assistant's next turn after `history` (the last turn the user's): text and up
        to `max_motions` motions, each standing in `text` as <motion:k>."""
        call, options = CallRecord(), options or GenerationOptions()
        if not history or history[-1].role != "user":
            raise InvalidInput("a chat history must end with the user's turn", field="history")
        dialogue = self._dialogue(history, motions or {}, call)
        low, high = self._free_steps(None)
        spec = OutputSpec(2, low, high, text=True, max_motions=max_motions)
        gen = self._generate(dialogue, spec, options, call)
        segments, _ = split_segments(gen.token_ids, self.vocab)
        parts: list[str] = []
        out: list[np.ndarray] = []
        for segment in segments:
            if isinstance(segment, ParsedMotion):
                if segment.steps:
                    parts.append(f"<motion:{len(out)}>")
                    out.append(self._decode(segment.codes, call))
            else:
                parts.append(
                    str(
                        self.lm.tokenizer.decode(
                            [t for t in segment if t not in self.format.stop_ids],
                            skip_special_tokens=True,
                        )
                    )
                )
        return call.result("".join(parts).strip(), out)

    def add_person(
        self,
        motion: np.ndarray,
        text: str,
        anchor: int = 0,
        options: GenerationOptions | None = None,
    ) -> TaskResult:
        """One more person for a motion of P >= 1 persons (T, P, 262) (5.5.5): the new person
        is generated as the reaction to person `anchor`, with `text` as its caption; the
        result is (T', P + 1, 262)."""
        motion = checked_motion(motion, "motion", persons=None)
        if not 0 <= anchor < motion.shape[1]:
            raise InvalidInput(
                f"anchor {anchor} is not one of the {motion.shape[1]} persons", field="anchor"
            )
        reaction = self.react(motion[:, anchor], "a", caption=text, options=options)
        pair = reaction.motion
        group = np.concatenate([motion[: len(pair)], pair[:, 1:]], axis=1)
        return replace(reaction, motions=(group,))

    def group(
        self,
        caption: str,
        people: int,
        duration_s: float | None = None,
        options: GenerationOptions | None = None,
    ) -> TaskResult:
        """`people` >= 2 persons for `caption` (5.5.5, D.2): a pair first, then each further
        person as a reaction to the first, conditioned on the same caption."""
        if people < 2:
            raise InvalidInput("a group has at least two people", field="people")
        result = self.text_to_motion(caption, duration_s, options)
        tokens, seconds = result.tokens, result.timings.total_s
        for _ in range(people - 2):
            result = self.add_person(result.motion, caption, options=options)
            tokens, seconds = tokens + result.tokens, seconds + result.timings.total_s
        return replace(result, tokens=tokens, timings=replace(result.timings, total_s=seconds))

    def _dialogue(
        self, history: Sequence[ChatTurn], motions: Mapping[str, np.ndarray], call: CallRecord
    ) -> Dialogue:
        """The turns with each <motion:ID> replaced by that motion's X_m (encoded once)."""
        shown: dict[str, str] = {}

        def text_of(motion_id: str) -> str:
            if motion_id not in motions:
                raise InvalidInput(
                    f"the history refers to an unknown motion {motion_id!r}", field="motions"
                )
            if motion_id not in shown:
                codes = self._encode(
                    checked_motion(motions[motion_id], f"motions.{motion_id}"), call
                )
                shown[motion_id] = self._text(codes)
            return shown[motion_id]

        return tuple(
            Message(turn.role, MOTION_TAG.sub(lambda m: text_of(m.group(1)), turn.text))
            for turn in history
        )
