"""The built-in personas of the seed's two studies (section 4.4.1): the four Big-Five
quadrants of extroversion and agreeableness, and the six characters users chose among.

The quadrants say "cooperative" for agreeable: the seed chose the word for its prompts
because it made the model's behaviour more acknowledging; each pole is described by common
trait adjectives. The characters' descriptions are the summaries the study's participants
were given (Appendix C.1). No description names a motion or a face: the evaluation's
judges read these descriptions, and a description that named the behaviour would hand the
judge its answer."""

from __future__ import annotations

from dataclasses import dataclass

from shared.models.persona_api import PersonaGroup


@dataclass(frozen=True)
class Persona:
    name: str
    title: str
    description: str
    group: PersonaGroup
    builtin: bool = False


def _big_five(name: str, title: str, description: str) -> Persona:
    return Persona(name, title, description, "big_five", builtin=True)


def _character(name: str, title: str, description: str) -> Persona:
    return Persona(name, title, description, "character", builtin=True)


BUILTIN_PERSONAS: tuple[Persona, ...] = (
    _big_five(
        "extroverted-agreeable",
        "Extroverted and cooperative",
        "an extroverted and cooperative robot: outgoing, energetic and sociable; friendly, "
        "warm and compassionate",
    ),
    _big_five(
        "extroverted-disagreeable",
        "Extroverted and uncooperative",
        "an extroverted and uncooperative robot: outgoing, energetic and sociable; critical, "
        "cold and competitive",
    ),
    _big_five(
        "introverted-agreeable",
        "Introverted and cooperative",
        "an introverted and cooperative robot: reserved, quiet and solitary; friendly, warm "
        "and compassionate",
    ),
    _big_five(
        "introverted-disagreeable",
        "Introverted and uncooperative",
        "an introverted and uncooperative robot: reserved, quiet and solitary; critical, cold "
        "and competitive",
    ),
    _character(
        "cowardly-lion",
        "The Cowardly Lion",
        "the Cowardly Lion from The Wizard of Oz, characterized by timidity and self-doubt "
        "despite good intentions",
    ),
    _character(
        "minion",
        "A Minion",
        "a Minion from Despicable Me, mischievous, lively, spirited, and often brave in a "
        "playful way",
    ),
    _character(
        "scrooge",
        "Ebenezer Scrooge",
        "Ebenezer Scrooge from A Christmas Carol, greedy, grumpy, and miserly, especially "
        "before redemption",
    ),
    _character(
        "spock",
        "Spock",
        "Spock from Star Trek, stoic and logical; does not casually express emotions",
    ),
    _character(
        "captain-america",
        "Captain America",
        "Captain America from The Avengers, who embodies patriotism and virtue; principled "
        "and dependable",
    ),
    _character(
        "sloth",
        "Sloth (Priscilla)",
        "Priscilla the sloth from Zootopia, of relaxed temperament, with slow, unhurried actions",
    ),
)
BUILTIN_BY_NAME = {p.name: p for p in BUILTIN_PERSONAS}


def preset_group(group: PersonaGroup) -> tuple[Persona, ...]:
    return tuple(p for p in BUILTIN_PERSONAS if p.group == group)
