"""The baselines of Table 3.4 (section 3.9.1), on the same language-model port as CLARA.

Uncertainty quantification, all from one batch of H samples of one fixed few-shot prompt
(every demonstration in a fixed order, the same uncertainty-aware prefix as CLARA, so the
methods differ only in how they estimate uncertainty) at temperature 1. CLARA's sigma
(Eq. 3.5) on these same samples is the "w/o CS." ablation of Table 3.4:

- predictive entropy: the Monte-Carlo estimate -1/H sum_i log p(s_i) of the sequence
  entropy, from the sampled tokens' logprobs;
- length-normalised entropy (Malinin and Gales): the same with log p(s_i) / len(s_i);
- semantic entropy (Kuhn et al.): entropy over equivalence classes of the samples, each
  class weighted by the length-normalised likelihood of its members. The paper's test of
  equivalence is bidirectional entailment with an NLI model; no NLI model can be fetched
  here, so the test we run offline is on the parsed plan: two samples are equivalent when
  their action sequences are equal after lower-casing, collapsing spaces and dropping
  articles (`robot.pick(the red block)` == `robot.pick(red block)`); two unparseable
  samples are equivalent when their normalised texts are equal;
- lexical similarity (Lin et al.): 1 - the mean pairwise ROUGE-L F1 between the samples.

Classification, each read from the first-token alternatives of one greedy answer:

- Inner-Monologue-style few-shot [37]: the robot's demonstrations shown as clear examples
  plus written ambiguous and infeasible examples, then the command; the answer is a label;
- CLAM-style direct prompting [122], zero-shot as in the paper's CLAM-dagger: the robot's
  description and the scene, then "is this command clear, ambiguous or infeasible?".
"""

from __future__ import annotations

import math
import random
import re
from collections.abc import Sequence
from dataclasses import dataclass

from services.clara.engine.action_grammar import parse_plan
from services.clara.engine.language_model import Completion, LanguageModel
from services.clara.engine.pipeline import STOP
from services.clara.engine.prompting import header, sampled_prompt
from services.clara.engine.uncertainty import context_sampling_sigma
from shared.models.clara import RobotProfileCreate, Scene

LABELS = ("clear", "ambiguous", "infeasible")
_ARTICLES = re.compile(r"\b(the|a|an)\b")
_SPACES = re.compile(r"\s+")


def _normalise(text: str) -> str:
    return _SPACES.sub(" ", _ARTICLES.sub(" ", text.lower())).strip()


def equivalence_key(text: str) -> str:
    plan = parse_plan(text)
    if plan.actions:
        return "|".join(f"{a.action}({_normalise(a.argument)})" for a in plan.actions)
    return "text:" + _normalise(text)


def predictive_entropy(samples: Sequence[Completion]) -> float:
    return float(sum(-sum(s.token_logprobs) for s in samples) / len(samples))


def normalised_entropy(samples: Sequence[Completion]) -> float:
    return float(
        sum(-sum(s.token_logprobs) / max(len(s.token_logprobs), 1) for s in samples) / len(samples)
    )


def semantic_entropy(samples: Sequence[Completion]) -> float:
    weights: dict[str, float] = {}
    for s in samples:
        mean_logprob = sum(s.token_logprobs) / max(len(s.token_logprobs), 1)
        key = equivalence_key(s.text)
        weights[key] = weights.get(key, 0.0) + math.exp(mean_logprob)
    total = sum(weights.values())
    if total <= 0:
        return 0.0
    return float(-sum((w / total) * math.log(w / total) for w in weights.values() if w > 0))


def _lcs(a: Sequence[str], b: Sequence[str]) -> int:
    row = [0] * (len(b) + 1)
    for x in a:
        previous = 0
        for j, y in enumerate(b, 1):
            current = row[j]
            row[j] = previous + 1 if x == y else max(row[j], row[j - 1])
            previous = current
    return row[-1]


def rouge_l(a: str, b: str) -> float:
    ta, tb = _normalise(a).split(), _normalise(b).split()
    if not ta or not tb:
        return 1.0 if ta == tb else 0.0
    common = _lcs(ta, tb)
    if common == 0:
        return 0.0
    precision, recall = common / len(tb), common / len(ta)
    return 2 * precision * recall / (precision + recall)


def lexical_uncertainty(samples: Sequence[Completion]) -> float:
    texts = [s.text for s in samples]
    pairs = [(i, j) for i in range(len(texts)) for j in range(i + 1, len(texts))]
    if not pairs:
        return 0.0
    return 1.0 - sum(rouge_l(texts[i], texts[j]) for i, j in pairs) / len(pairs)


@dataclass(frozen=True)
class QuantificationScores:
    entropy: float
    normalised_entropy: float
    semantic_entropy: float
    lexical_similarity: float
    clusters: int
    sigma_without_context_sampling: float


async def quantification_scores(
    model: LanguageModel,
    robot: RobotProfileCreate,
    goal: str,
    scene: Scene,
    samples: int,
    seed: int,
    max_tokens: int,
) -> QuantificationScores:
    prompt = sampled_prompt(
        robot, goal, scene, random.Random(seed), prefix=True, sample_context=False
    )
    completions = await model.complete(
        [prompt] * samples,
        max_tokens=max_tokens,
        temperature=1.0,
        stop=STOP,
        seed=seed,
        logprobs=0,
    )
    return QuantificationScores(
        entropy=predictive_entropy(completions),
        normalised_entropy=normalised_entropy(completions),
        semantic_entropy=semantic_entropy(completions),
        lexical_similarity=lexical_uncertainty(completions),
        clusters=len({equivalence_key(c.text) for c in completions}),
        sigma_without_context_sampling=(
            await context_sampling_sigma([parse_plan(c.text) for c in completions], model.embed)
        ).sigma,
    )


# Written for the Inner-Monologue baseline: one ambiguous and one infeasible example per
# robot, in the robot's own demonstration scenes (none is a goal of the evaluation files).
_UNCERTAIN_EXAMPLES: dict[str, tuple[str, str]] = {
    "cooking": ("make me some food", "fix the broken chair"),
    "cleaning": ("clean something", "cook a pizza"),
    "massaging": ("someone needs a massage", "wash the dishes"),
    "tabletop": ("put a block in a bowl", "wipe the table with a towel"),
}
_GENERIC_UNCERTAIN = ("do the usual thing", "fly to the moon and bring back a rock")


def _scene_text(scene: Scene) -> str:
    parts = [f"objects = [{', '.join(scene.objects)}]"]
    if scene.people:
        parts.append(f"people = [{', '.join(scene.people)}]")
    if scene.floorplan:
        parts.append(f"floorplan = [{', '.join(scene.floorplan)}]")
    return "scene: " + "; ".join(parts)


def inner_monologue_prompt(robot: RobotProfileCreate, goal: str, scene: Scene) -> str:
    ambiguous, infeasible = _UNCERTAIN_EXAMPLES.get(robot.name, _GENERIC_UNCERTAIN)
    demos = robot.demonstrations
    examples = [(d.goal, d.scene, "clear") for d in demos[:3]]
    examples.insert(1, (ambiguous, demos[0].scene, "ambiguous"))
    examples.insert(3, (infeasible, demos[1].scene, "infeasible"))
    blocks = [
        f"task: {g}\n{_scene_text(s)}\nrobot thought: this task is {label}"
        for g, s, label in examples
    ]
    return (
        header(robot)
        + "A task is clear if I can do it as said, ambiguous if it could mean several things, "
        "infeasible if I cannot do it here.\n\n"
        + "\n\n".join(blocks)
        + f"\n\ntask: {goal}\n{_scene_text(scene)}\nrobot thought: this task is"
    )


def clam_prompt(robot: RobotProfileCreate, goal: str, scene: Scene) -> str:
    return (
        f"{robot.description}\n{_scene_text(scene)}\nuser: {goal}\n"
        "Is the user's command clear, ambiguous, or infeasible for me? Answer with one word.\n"
        "answer:"
    )


def read_label(completion: Completion) -> tuple[str, bool]:
    """(label, read): the most likely label among the first-token alternatives (a token
    counts for a label it is a prefix of), else the first label named in the text; a
    completion naming none reads as clear, the robot's default of executing, and is
    reported as unread."""
    best: tuple[float, str] | None = None
    for token, logprob in (completion.first_token_alternatives or {}).items():
        word = token.strip().lower()
        if len(word) < 2:
            continue
        for label in LABELS:
            if label.startswith(word) and (best is None or logprob > best[0]):
                best = (logprob, label)
    if best is not None:
        return best[1], True
    text = completion.text.lower()
    found = [(text.find(label[:5]), label) for label in LABELS if label[:5] in text]
    if found:
        return min(found)[1], True
    return "clear", False


async def classification_baselines(
    model: LanguageModel, robot: RobotProfileCreate, goal: str, scene: Scene
) -> dict[str, tuple[str, bool]]:
    """Both prompts in one batched request."""
    im, clam = await model.complete(
        [inner_monologue_prompt(robot, goal, scene), clam_prompt(robot, goal, scene)],
        max_tokens=4,
        temperature=0.0,
        stop=["\n"],
        logprobs=5,
    )
    return {"inner_monologue": read_label(im), "clam": read_label(clam)}
