"""The two proxies of the user study's identification (Fig. 4.7).

- Distinguishable: a multinomial logistic regression over a trial's behaviour (the time
  share of each motion and each face, per situation) is trained on the trials of one seed
  block and identifies the persona of the other block's trials. It shows that the personas
  behave differently; it cannot show that they look like who they are meant to be.
- Recognisable: a judge reads the plain-language account of a trial and the candidates'
  descriptions (the summaries the study's participants read) and picks one. The embedding
  judge takes the description nearest the account (cosine of all-MiniLM-L6-v2 embeddings,
  a model that did not write the databases); the LLM judge scores each candidate's title as
  the answer, calibrated by its score after a content-free account."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pipelines.persona_eval.traces import SITUATIONS, Trace
from services.persona.engine.presets import Persona
from services.persona.llm_choices import LLMChoiceModel
from shared.clients.llm import LLMClient
from shared.models.llm import EmbeddingRequest
from shared.models.persona import FACES, MOTIONS


@dataclass(frozen=True)
class Identification:
    accuracy: float
    confusion: list[list[int]]  # [true persona][predicted persona]
    trials: int

    def as_json(self, labels: Sequence[str]) -> dict[str, object]:
        return {
            "accuracy": self.accuracy,
            "confusion": self.confusion,
            "labels": list(labels),
            "trials": self.trials,
        }


def identification(truth: Sequence[int], predicted: Sequence[int], classes: int) -> Identification:
    confusion = np.zeros((classes, classes), dtype=int)
    for t, p in zip(truth, predicted, strict=True):
        confusion[t, p] += 1
    return Identification(
        float(np.trace(confusion) / max(len(truth), 1)), confusion.tolist(), len(truth)
    )


def features(trial: Sequence[Trace]) -> np.ndarray:
    """Per situation: the time share of each motion, then of each face."""
    width = len(MOTIONS) + len(FACES)
    vector = np.zeros(len(SITUATIONS) * width)
    for trace in trial:
        base = SITUATIONS.index(trace.situation) * width
        for state, share in trace.time_share().items():
            vector[base + MOTIONS.index(state.motion)] += share
            vector[base + len(MOTIONS) + FACES.index(state.face)] += share
    return vector


def train_classifier(
    x: np.ndarray, y: np.ndarray, classes: int, *, steps: int = 500, l2: float = 1e-3
) -> np.ndarray:
    """Multinomial logistic regression by full-batch gradient descent; returns weights."""
    xb = np.hstack([x, np.ones((len(x), 1))])
    weights = np.zeros((xb.shape[1], classes))
    onehot = np.eye(classes)[y]
    for _ in range(steps):
        logits = xb @ weights
        logits -= logits.max(axis=1, keepdims=True)
        p = np.exp(logits)
        p /= p.sum(axis=1, keepdims=True)
        weights -= 0.5 * (xb.T @ (p - onehot) / len(xb) + l2 * weights)
    return weights


def classify(weights: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.argmax(np.hstack([x, np.ones((len(x), 1))]) @ weights, axis=1)


def distinguishable(
    train: Sequence[tuple[int, Sequence[Trace]]],
    test: Sequence[tuple[int, Sequence[Trace]]],
    classes: int,
) -> Identification:
    x = np.array([features(t) for _, t in train])
    y = np.array([label for label, _ in train])
    weights = train_classifier(x, y, classes)
    predicted = classify(weights, np.array([features(t) for _, t in test]))
    return identification([label for label, _ in test], predicted.tolist(), classes)


class EmbeddingJudge:
    def __init__(self, client: LLMClient, model: str | None = None) -> None:
        self.client, self.model = client, model

    async def _embed(self, texts: Sequence[str]) -> np.ndarray:
        vectors = []
        for start in range(0, len(texts), 256):
            response = await self.client.embed(
                EmbeddingRequest(model=self.model, input=list(texts[start : start + 256]))
            )
            vectors += [d.embedding for d in sorted(response.data, key=lambda d: d.index)]
        matrix = np.asarray(vectors, dtype=np.float64)
        return matrix / np.linalg.norm(matrix, axis=1, keepdims=True)

    async def pick(self, accounts: Sequence[str], candidates: Sequence[Persona]) -> list[int]:
        described = await self._embed([p.description for p in candidates])
        told = await self._embed(accounts)
        return np.argmax(told @ described.T, axis=1).tolist()


def judge_prompt(account: str, candidates: Sequence[Persona]) -> str:
    options = "\n".join(f"- {p.title}: {p.description}" for p in candidates)
    return (
        "A robot interacted with people. Here is what it did:\n"
        f"{account}\n\nWhich of these personas does the robot's behaviour seem most similar "
        f"to?\n{options}\n\nAnswer: The robot is most similar to"
    )


class LanguageModelJudge:
    def __init__(self, model: LLMChoiceModel) -> None:
        self.model = model

    async def pick(self, accounts: Sequence[str], candidates: Sequence[Persona]) -> list[int]:
        titles = [f" {p.title}" for p in candidates]
        baseline = await self.model.label_scores(judge_prompt("N/A", candidates), titles)
        if baseline is None:
            raise RuntimeError("the LLM judge needs a server that scores prompts (echo, logprobs)")
        picks = []
        for text in accounts:
            scores = await self.model.label_scores(judge_prompt(text, candidates), titles)
            assert scores is not None
            picks.append(int(np.argmax(np.subtract(scores, baseline))))
        return picks
