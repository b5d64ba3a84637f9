"""A plain-language account of what a robot did, as a person who watched it could tell it
("when a person approached, it hid away with a scared face"). The judges of the
recognisable proxy read only this: never the persona's name, description or database."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

from pipelines.persona_eval.traces import Segment, Trace
from shared.models.persona import Observation

MOTION_WORDS = {
    "wave hand big": "waved its hand widely",
    "wave hand small": "gave a small wave",
    "look around": "looked around",
    "attract to come closer": "beckoned the person to come closer",
    "small bow": "made a small bow",
    "cry": "cried",
    "push away": "pushed the person away",
    "hide away": "hid away",
    "read book": "read a book",
    "standstill": "stood still",
    "yawn": "yawned",
    "teasing": "teased the person",
    "cross arms": "crossed its arms",
}
FACE_WORDS = {
    "neutral": "a neutral face",
    "smile": "a smile",
    "cry": "a crying face",
    "angry": "an angry face",
    "scared": "a scared face",
    "excited": "an excited face",
    "reading book": "its eyes on a book",
    "confused": "a confused face",
    "yes": "a face saying yes",
    "tongue out": "its tongue out",
    "yawn": "a yawning face",
    "nod head": "a nodding face",
}


def situation_words(cues: Observation | None) -> str:
    if cues is None:
        return "at first"
    if cues.approach == "approach":
        return "when a person approached"
    if cues.approach == "leave":
        return "when a person walked away"
    if cues.hand_motion == "waving":
        return "when a person waved at it"
    if cues.hands == 2:
        return "when a person raised both hands"
    if cues.hands == 1:
        return "when a person raised a hand"
    if cues.gaze == "gaze":
        return (
            "when a person stood close and looked at it"
            if cues.distance == "close"
            else ("when a person looked at it from afar")
        )
    return "when a person paid it no attention"


def sentence(segment: Segment) -> str:
    s = segment.state
    return f"{situation_words(segment.cues)}, it {MOTION_WORDS[s.motion]} with {FACE_WORDS[s.face]}"


def account(traces: Sequence[Trace], sentences: int = 6) -> str:
    """The `sentences` most frequent things the robot did over these traces, by how long it
    did them; short, so an embedding model reads all of it."""
    weight: defaultdict[str, float] = defaultdict(float)
    for trace in traces:
        for segment in trace.segments:
            weight[sentence(segment)] += max(segment.end_s - segment.start_s, 0.05)
    top = sorted(weight, key=lambda text: -weight[text])[:sentences]
    return " ".join(f"{text[0].upper()}{text[1:]}." for text in top)
