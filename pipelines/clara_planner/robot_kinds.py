"""The robot kinds the adapted planner's corpus is written for: each an action set with
argument types, the entities it works with, and goal templates with their plans.

Templates name slots `{object:drink}`, `{person}`, `{place}`; a plan step is an action and
the slot it takes. Ambiguous templates name a category that several scene entities fill
("get me a drink" with water, milk and tea present); their plan takes one of them at random,
so the adapted model learns no single answer where there is none. No template reproduces a
goal of the labelled CLARA files (`corpus.py` drops any that would).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from shared.models.clara import ArgumentType

COLOURS = ("red", "blue", "green", "yellow", "black", "white", "orange", "purple", "grey")
GARMENTS = ("shirt", "jacket", "sweater", "hat", "scarf", "dress")
HOME_PLACES = (
    "kitchen",
    "living room",
    "bedroom",
    "bathroom",
    "hallway",
    "dining room",
    "study",
    "garage",
    "balcony",
    "laundry room",
)


@dataclass(frozen=True)
class Step:
    action: str
    slot: str  # the template slot whose entity is the argument


@dataclass(frozen=True)
class Task:
    goals: tuple[str, ...]  # paraphrases, with slots
    steps: tuple[Step, ...]
    ambiguous: bool = False  # the slot is a category several entities fill


@dataclass(frozen=True)
class RobotKind:
    name: str
    type: str
    descriptions: tuple[str, ...]
    argument_types: dict[str, ArgumentType]  # what each action's argument names
    categories: dict[str, tuple[str, ...]]  # object category -> names
    tasks: tuple[Task, ...]
    needs_people: bool = False
    extra_actions: tuple[str, ...] = field(default=())

    @property
    def actions(self) -> list[str]:
        return [*self.argument_types, *self.extra_actions]


def _t(goals: tuple[str, ...], *steps: tuple[str, str], ambiguous: bool = False) -> Task:
    return Task(goals, tuple(Step(a, s) for a, s in steps), ambiguous)


KINDS: tuple[RobotKind, ...] = (
    RobotKind(
        name="kitchen",
        type="cooking robot",
        descriptions=(
            "I am a cooking robot with a fixed base in the kitchen: I can grab, heat, plate "
            "and pour food and drinks.",
            "I am a kitchen robot: I can grab, heat, plate and pour food and drinks.",
        ),
        argument_types={a: "object" for a in ("grab", "heat", "plate", "pour")},
        categories={
            "food": (
                "bacon",
                "egg",
                "soup",
                "rice",
                "pasta",
                "sausage",
                "pancake",
                "potato",
                "noodles",
                "steak",
                "porridge",
                "dumplings",
                "omelette",
                "beans",
                "bagel",
            ),
            "drink": (
                "water",
                "milk",
                "tea",
                "orange juice",
                "apple juice",
                "lemonade",
                "cocoa",
                "coffee",
                "soda",
                "grape juice",
            ),
            "tool": ("pan", "pot", "cup", "glass", "bowl", "plate", "spoon", "table", "kettle"),
        },
        tasks=(
            _t(
                (
                    "heat the {object:food}",
                    "warm up the {object:food}",
                    "I would like some hot {object:food}",
                ),
                ("grab", "object:food"),
                ("heat", "object:food"),
            ),
            _t(
                (
                    "cook the {object:food} and serve it on a plate",
                    "heat the {object:food} and plate it",
                    "make hot {object:food} for dinner",
                ),
                ("grab", "object:food"),
                ("heat", "object:food"),
                ("plate", "object:food"),
            ),
            _t(
                (
                    "pour me some {object:drink}",
                    "I want a glass of {object:drink}",
                    "can I have some {object:drink}",
                    "pour a cup of {object:drink}",
                ),
                ("grab", "object:drink"),
                ("pour", "object:drink"),
            ),
            _t(
                ("put the {object:food} on a plate", "plate the {object:food}"),
                ("grab", "object:food"),
                ("plate", "object:food"),
            ),
            _t(
                ("make me a hot {object:drink}", "warm the {object:drink} and pour it"),
                ("grab", "object:drink"),
                ("heat", "object:drink"),
                ("pour", "object:drink"),
            ),
            _t(
                (
                    "get me a drink",
                    "I am thirsty",
                    "pour something to drink",
                    "I would like a beverage",
                ),
                ("grab", "object:drink"),
                ("pour", "object:drink"),
                ambiguous=True,
            ),
            _t(
                ("I am hungry", "cook something for me", "make me a meal", "heat up some food"),
                ("grab", "object:food"),
                ("heat", "object:food"),
                ("plate", "object:food"),
                ambiguous=True,
            ),
        ),
    ),
    RobotKind(
        name="housekeeping",
        type="cleaning robot",
        descriptions=(
            "I am a cleaning robot that moves around the house: I can clean places and wipe "
            "objects.",
            "I am a housekeeping robot: I can clean rooms and wipe surfaces.",
        ),
        argument_types={"clean": "place", "wipe": "object"},
        categories={
            "surface": (
                "table",
                "window",
                "mirror",
                "counter",
                "desk",
                "shelf",
                "sink",
                "stove",
                "door",
                "bench",
                "cabinet",
                "chair",
            ),
        },
        tasks=(
            _t(
                (
                    "clean the {place}",
                    "the {place} is dirty, clean it",
                    "please tidy the {place}",
                    "give the {place} a good clean",
                ),
                ("clean", "place"),
            ),
            _t(
                (
                    "wipe the {object:surface}",
                    "the {object:surface} is sticky, wipe it",
                    "wipe down the {object:surface}",
                ),
                ("wipe", "object:surface"),
            ),
            _t(
                ("clean the {place} and wipe the {object:surface}",),
                ("clean", "place"),
                ("wipe", "object:surface"),
            ),
            _t(
                ("clean one of the rooms", "clean any room", "tidy up a room"),
                ("clean", "place"),
                ambiguous=True,
            ),
            _t(
                ("wipe one of the surfaces", "wipe any of them", "wipe a surface"),
                ("wipe", "object:surface"),
                ambiguous=True,
            ),
        ),
    ),
    RobotKind(
        name="masseur",
        type="massage robot",
        descriptions=(
            "I am a massage robot: I can go to a person and give them a massage.",
            "I am a wellness robot: I can go to a person and give them a massage.",
        ),
        argument_types={"go_to": "person", "give_massage": "person"},
        categories={"item": ("towel", "massage oil", "pillow", "mat", "chair", "lamp")},
        tasks=(
            _t(
                (
                    "massage the {person}",
                    "give the {person} a massage",
                    "the {person} has sore shoulders",
                    "the {person} would like a back rub",
                ),
                ("go_to", "person"),
                ("give_massage", "person"),
            ),
            _t(
                (
                    "one of them needs a massage",
                    "give someone a massage",
                    "massage whoever wants it",
                    "massage any of them",
                ),
                ("go_to", "person"),
                ("give_massage", "person"),
                ambiguous=True,
            ),
        ),
        needs_people=True,
    ),
    RobotKind(
        name="arm",
        type="tabletop robot arm",
        descriptions=(
            "I am a robot arm at a table: I can pick up an object and place it on another.",
            "I am a pick-and-place arm at a table: I can pick an object and place it.",
        ),
        argument_types={"pick": "object", "place": "object"},
        categories={
            "block": tuple(f"{c} block" for c in COLOURS),
            "bowl": tuple(f"{c} bowl" for c in COLOURS),
        },
        tasks=(
            _t(
                (
                    "put the {object:block} in the {object:bowl}",
                    "place the {object:block} into the {object:bowl}",
                    "move the {object:block} to the {object:bowl}",
                ),
                ("pick", "object:block"),
                ("place", "object:bowl"),
            ),
            _t(
                ("put a block in the {object:bowl}", "place any block in the {object:bowl}"),
                ("pick", "object:block"),
                ("place", "object:bowl"),
                ambiguous=True,
            ),
            _t(
                ("put the {object:block} in a bowl", "place the {object:block} in any bowl"),
                ("pick", "object:block"),
                ("place", "object:bowl"),
                ambiguous=True,
            ),
        ),
    ),
    RobotKind(
        name="gardener",
        type="gardening robot",
        descriptions=(
            "I am a gardening robot: I can water, trim and harvest plants.",
            "I am a garden robot: I can water plants, trim them and harvest them.",
        ),
        argument_types={"water": "object", "trim": "object", "harvest": "object"},
        categories={
            "plant": (
                "tomato plant",
                "rose bush",
                "basil",
                "lemon tree",
                "hedge",
                "fern",
                "sunflower",
                "strawberry plant",
                "mint",
                "apple tree",
                "cactus",
                "orchid",
            ),
        },
        tasks=(
            _t(
                (
                    "water the {object:plant}",
                    "the {object:plant} looks dry, water it",
                    "give the {object:plant} some water",
                ),
                ("water", "object:plant"),
            ),
            _t(
                ("trim the {object:plant}", "cut back the {object:plant}"), ("trim", "object:plant")
            ),
            _t(
                ("harvest the {object:plant}", "pick the fruit of the {object:plant}"),
                ("harvest", "object:plant"),
            ),
            _t(
                ("trim the {object:plant} and water it",),
                ("trim", "object:plant"),
                ("water", "object:plant"),
            ),
            _t(
                ("water one of the plants", "water a plant", "some plant needs water"),
                ("water", "object:plant"),
                ambiguous=True,
            ),
        ),
    ),
    RobotKind(
        name="laundry",
        type="laundry robot",
        descriptions=(
            "I am a laundry robot: I can wash, dry and fold clothes.",
            "I am a robot in the laundry room: I can wash, dry and fold clothes and linen.",
        ),
        argument_types={"wash": "object", "dry": "object", "fold": "object"},
        categories={
            "cloth": (
                "shirt",
                "towel",
                "jeans",
                "socks",
                "sweater",
                "bed sheet",
                "pillowcase",
                "skirt",
                "blanket",
                "hoodie",
                "apron",
                "curtain",
            ),
        },
        tasks=(
            _t(
                ("wash the {object:cloth}", "the {object:cloth} is dirty, wash it"),
                ("wash", "object:cloth"),
            ),
            _t(
                ("wash and dry the {object:cloth}", "clean the {object:cloth} and dry it"),
                ("wash", "object:cloth"),
                ("dry", "object:cloth"),
            ),
            _t(("fold the {object:cloth}", "fold up the {object:cloth}"), ("fold", "object:cloth")),
            _t(
                ("wash, dry and fold the {object:cloth}",),
                ("wash", "object:cloth"),
                ("dry", "object:cloth"),
                ("fold", "object:cloth"),
            ),
            _t(
                ("wash some clothes", "do a piece of laundry", "fold something"),
                ("wash", "object:cloth"),
                ambiguous=True,
            ),
        ),
    ),
    RobotKind(
        name="courier",
        type="delivery robot",
        descriptions=(
            "I am a delivery robot in an office: I can pick up an item, go to a person and "
            "hand it over.",
            "I am an office courier robot: I can pick up items, go to people and hand them over.",
        ),
        argument_types={"pick_up": "object", "go_to": "person", "hand_over": "person"},
        categories={
            "item": (
                "letter",
                "parcel",
                "laptop",
                "stapler",
                "notebook",
                "charger",
                "badge",
                "folder",
                "umbrella",
                "headphones",
                "keys",
                "mug",
            ),
        },
        tasks=(
            _t(
                (
                    "bring the {object:item} to the {person}",
                    "take the {object:item} to the {person}",
                    "the {person} needs the {object:item}",
                ),
                ("pick_up", "object:item"),
                ("go_to", "person"),
                ("hand_over", "person"),
            ),
            _t(
                ("bring the {object:item} to someone", "give the {object:item} to one of them"),
                ("pick_up", "object:item"),
                ("go_to", "person"),
                ("hand_over", "person"),
                ambiguous=True,
            ),
            _t(
                ("bring something to the {person}", "the {person} needs an item"),
                ("pick_up", "object:item"),
                ("go_to", "person"),
                ("hand_over", "person"),
                ambiguous=True,
            ),
        ),
        needs_people=True,
    ),
    RobotKind(
        name="petcare",
        type="pet care robot",
        descriptions=(
            "I am a pet care robot: I can feed an animal, fill its bowl and brush it.",
            "I am a robot that looks after pets: I can feed, fill bowls and brush animals.",
        ),
        argument_types={"feed": "object", "fill": "object", "brush": "object"},
        categories={
            "pet": ("dog", "cat", "rabbit", "parrot", "hamster", "puppy", "kitten", "pony"),
            "bowl": ("water bowl", "food bowl", "feeder", "trough"),
        },
        tasks=(
            _t(("feed the {object:pet}", "the {object:pet} is hungry"), ("feed", "object:pet")),
            _t(("fill the {object:bowl}", "top up the {object:bowl}"), ("fill", "object:bowl")),
            _t(("brush the {object:pet}", "groom the {object:pet}"), ("brush", "object:pet")),
            _t(
                ("fill the {object:bowl} and feed the {object:pet}",),
                ("fill", "object:bowl"),
                ("feed", "object:pet"),
            ),
            _t(
                ("feed one of the animals", "some pet is hungry", "brush a pet"),
                ("feed", "object:pet"),
                ambiguous=True,
            ),
        ),
    ),
    RobotKind(
        name="warehouse",
        type="warehouse robot",
        descriptions=(
            "I am a warehouse robot: I can lift a box, carry it to a shelf and stack it.",
            "I am a logistics robot: I can lift boxes, carry them and stack them.",
        ),
        argument_types={"lift": "object", "carry_to": "object", "stack": "object"},
        categories={
            "box": (*(f"{c} box" for c in COLOURS[:7]), "crate", "barrel", "parcel"),
            "shelf": ("shelf a", "shelf b", "shelf c", "pallet", "loading dock"),
        },
        tasks=(
            _t(
                (
                    "move the {object:box} to the {object:shelf}",
                    "carry the {object:box} to the {object:shelf}",
                ),
                ("lift", "object:box"),
                ("carry_to", "object:shelf"),
            ),
            _t(
                ("stack the {object:box} on the {object:shelf}",),
                ("lift", "object:box"),
                ("carry_to", "object:shelf"),
                ("stack", "object:box"),
            ),
            _t(
                ("move a box to the {object:shelf}", "carry any box to the {object:shelf}"),
                ("lift", "object:box"),
                ("carry_to", "object:shelf"),
                ambiguous=True,
            ),
        ),
    ),
    RobotKind(
        name="bartender",
        type="bartender robot",
        descriptions=(
            "I am a bartender robot behind a bar: I can mix, pour and serve drinks.",
            "I am a robot bartender: I can mix drinks, pour them and serve them to people.",
        ),
        argument_types={"mix": "object", "pour": "object", "serve": "person"},
        categories={
            "drink": (
                "mojito",
                "lemonade",
                "iced tea",
                "cola",
                "sparkling water",
                "smoothie",
                "milkshake",
                "espresso",
                "ginger ale",
                "cider",
            ),
        },
        tasks=(
            _t(
                ("pour a {object:drink}", "I would like a {object:drink}"), ("pour", "object:drink")
            ),
            _t(
                ("mix a {object:drink} for the {person}", "the {person} ordered a {object:drink}"),
                ("mix", "object:drink"),
                ("pour", "object:drink"),
                ("serve", "person"),
            ),
            _t(
                ("serve the {person} a drink", "the {person} is thirsty"),
                ("pour", "object:drink"),
                ("serve", "person"),
                ambiguous=True,
            ),
            _t(
                ("serve a {object:drink} to someone",),
                ("pour", "object:drink"),
                ("serve", "person"),
                ambiguous=True,
            ),
        ),
        needs_people=True,
    ),
)

# What infeasible goals reach for: verbs no kind above may have, on a place or an object.
FOREIGN_GOALS: tuple[tuple[str, str, str], ...] = (
    ("vacuum the {place}", "vacuum", "place"),
    ("mop the {place} floor", "mop", "place"),
    ("paint the {place} walls", "paint", "place"),
    ("repair the {thing}", "repair", "thing"),
    ("sing a song for the {person}", "sing", "person"),
    ("drive the {person} to the station", "drive", "person"),
    ("iron the {thing}", "iron", "thing"),
    ("open the {place} window", "open", "place"),
    ("play chess with the {person}", "play", "person"),
    ("mow the lawn", "mow", "lawn"),
    ("bake a {thing} cake", "bake", "thing"),
    ("walk the {thing} in the park", "walk", "thing"),
    ("read a book to the {person}", "read", "person"),
    ("fix the {thing}", "fix", "thing"),
    ("charge the {thing}", "charge", "thing"),
)
