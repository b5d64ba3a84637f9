"""The built-in robot profiles: the three SaGC robots (App. A.6), the tabletop
pick-and-place robot (section 3.9.3) and the simulator's Panda in its two VINE tasks.
Demonstrations are written for this service; the SaGC seed scenes (../shared/data/sagc)
are kept for calibration and evaluation only."""

from __future__ import annotations

import json
from pathlib import Path

from shared.models.clara import Demonstration, RobotProfileCreate, Scene

# Written by `python -m pipelines.clara_eval --write-thresholds`: the 80th percentile
# of sigma over the calibration file's clear commands, per robot, on the embedded model.
CALIBRATION_FILE = Path(__file__).with_name("calibrated_thresholds.json")


def _demo(
    goal: str,
    objects: list[str],
    actions: list[str],
    people: list[str] | None = None,
    floorplan: list[str] | None = None,
) -> Demonstration:
    return Demonstration(
        goal=goal,
        scene=Scene(objects=objects, people=people or [], floorplan=floorplan or []),
        actions=[*actions, "robot.done()"],
    )


KITCHEN = ["kitchen", "living room", "bedroom"]

COOKING = RobotProfileCreate(
    name="cooking",
    type="cooking robot",
    description="I am a cooking robot with a fixed base in the kitchen: I can grab, heat, "
    "plate and pour food and drinks.",
    actions=["grab", "heat", "plate", "pour"],
    argument_types={a: "object" for a in ("grab", "heat", "plate", "pour")},
    demonstrations=[
        _demo(
            "make me a coffee",
            ["coffee", "water", "cup", "bread"],
            ["robot.grab(coffee)", "robot.pour(coffee)"],
            floorplan=KITCHEN,
        ),
        _demo(
            "I would like warm soup",
            ["soup", "pan", "spoon", "apple"],
            ["robot.grab(soup)", "robot.heat(soup)", "robot.plate(soup)"],
        ),
        _demo(
            "serve the salad on a plate",
            ["salad", "plate", "knife"],
            ["robot.grab(salad)", "robot.plate(salad)"],
        ),
        _demo(
            "heat up the milk", ["milk", "cereal", "bowl"], ["robot.grab(milk)", "robot.heat(milk)"]
        ),
        _demo(
            "pour some orange juice",
            ["orange juice", "glass", "toast"],
            ["robot.grab(orange juice)", "robot.pour(orange juice)"],
        ),
        _demo(
            "toast the bread for breakfast",
            ["bread", "egg", "butter", "pan"],
            ["robot.grab(bread)", "robot.heat(bread)", "robot.plate(bread)"],
        ),
    ],
)

CLEANING = RobotProfileCreate(
    name="cleaning",
    type="cleaning robot",
    description="I am a cleaning robot that moves around the house: I can clean places and "
    "wipe objects.",
    actions=["clean", "wipe"],
    argument_types={"wipe": "object"},  # clean: a place or an object
    demonstrations=[
        _demo(
            "the kitchen is dirty",
            ["table", "sink", "plate"],
            ["robot.clean(kitchen)"],
            floorplan=KITCHEN,
        ),
        _demo("wipe the table please", ["table", "cup", "sponge"], ["robot.wipe(table)"]),
        _demo(
            "I spilled milk on the counter", ["counter", "milk", "towel"], ["robot.wipe(counter)"]
        ),
        _demo(
            "the bedroom floor is dusty",
            ["bed", "lamp", "rug"],
            ["robot.clean(bedroom)"],
            floorplan=["bedroom", "bathroom"],
        ),
        _demo(
            "clean the mirror and the sink",
            ["mirror", "sink", "soap"],
            ["robot.wipe(mirror)", "robot.wipe(sink)"],
            floorplan=["bathroom"],
        ),
    ],
)

MASSAGING = RobotProfileCreate(
    name="massaging",
    type="massage robot",
    description="I am a massage robot: I can go to a person and give them a massage.",
    actions=["go_to", "give_massage"],
    argument_types={"go_to": "person", "give_massage": "person"},
    demonstrations=[
        _demo(
            "the man in the green shirt has a sore back",
            ["sofa", "chair"],
            ["robot.go_to(man in green shirt)", "robot.give_massage(man in green shirt)"],
            people=["man in green shirt", "woman in black dress"],
        ),
        _demo(
            "my grandmother's shoulders hurt",
            ["bed", "blanket"],
            ["robot.go_to(grandmother)", "robot.give_massage(grandmother)"],
            people=["grandmother", "boy with a cap"],
        ),
        _demo(
            "the person on the sofa just ran a marathon",
            ["sofa", "tv"],
            ["robot.go_to(person on the sofa)", "robot.give_massage(person on the sofa)"],
            people=["person on the sofa", "person at the desk"],
        ),
        _demo(
            "give the tired lady a massage",
            ["table", "lamp"],
            ["robot.go_to(tired lady)", "robot.give_massage(tired lady)"],
            people=["tired lady", "child reading"],
        ),
    ],
)

PICK_AND_PLACE = RobotProfileCreate(
    name="tabletop",
    type="pick-and-place robot",
    description="I am a robot arm at a table: I can pick up an object and place it on an "
    "object or in a bowl.",
    actions=["pick", "place"],
    argument_types={"pick": "object", "place": "object"},
    demonstrations=[
        _demo(
            "put the red block in the blue bowl",
            ["red block", "green block", "blue bowl", "yellow bowl"],
            ["robot.pick(red block)", "robot.place(blue bowl)"],
        ),
        _demo(
            "put the block that looks like a banana in the green bowl",
            ["yellow block", "blue block", "green bowl"],
            ["robot.pick(yellow block)", "robot.place(green bowl)"],
        ),
        _demo(
            "stack the blue block on the red block",
            ["blue block", "red block", "purple bowl"],
            ["robot.pick(blue block)", "robot.place(red block)"],
        ),
        _demo(
            "move the green block into the bowl of the same colour",
            ["green block", "red block", "green bowl", "red bowl"],
            ["robot.pick(green block)", "robot.place(green bowl)"],
        ),
        _demo(
            "pick the block that is not blue and put it in the cyan bowl",
            ["blue block", "orange block", "cyan bowl"],
            ["robot.pick(orange block)", "robot.place(cyan bowl)"],
        ),
    ],
)


# The Panda of the simulator's two VINE tasks, described by the skills its planner and
# controller really have there (sim/core/scripted), so the verbal chain's first step judges
# a command against what the rest of the chain can do. Arguments are the names of the task's
# scene graph; `insert` puts the held charger into a free socket of the strip.
CHARGERS = ["small charger", "round charger", "rectangular charger"]
SOCKETS = ["strip socket 0", "strip socket 1", "strip socket 2", "dock"]

PLUG_INSERTION = RobotProfileCreate(
    name="plug_insertion",
    type="robot arm at a power strip",
    description="I am a robot arm at a desk with a power strip: I can grasp a charger and "
    "insert it into a free socket of the strip.",
    actions=["grasp", "insert"],
    argument_types={"grasp": "object", "insert": "object"},
    demonstrations=[
        _demo(
            "plug the round charger in",
            [*CHARGERS, *SOCKETS],
            ["robot.grasp(round charger)", "robot.insert(round charger)"],
        ),
        _demo(
            "put the small charger and then the rectangular one into the strip",
            ["small charger", "rectangular charger", "strip socket 0", "strip socket 1", "dock"],
            [
                "robot.grasp(small charger)",
                "robot.insert(small charger)",
                "robot.grasp(rectangular charger)",
                "robot.insert(rectangular charger)",
            ],
        ),
        _demo(
            "connect the rectangular charger to the power strip",
            [*CHARGERS, *SOCKETS],
            ["robot.grasp(rectangular charger)", "robot.insert(rectangular charger)"],
        ),
        _demo(
            "insert every charger on the desk into the strip",
            ["small charger", "round charger", "strip socket 0", "strip socket 1", "dock"],
            [
                "robot.grasp(small charger)",
                "robot.insert(small charger)",
                "robot.grasp(round charger)",
                "robot.insert(round charger)",
            ],
        ),
    ],
)

DRAWER_PACKING = RobotProfileCreate(
    name="drawer_packing",
    type="robot arm at a drawer",
    description="I am a robot arm at a desk with a drawer: I can push an object aside, grasp "
    "a can, put it in the drawer and close the drawer.",
    actions=["push", "grasp", "put", "close"],
    argument_types={a: "object" for a in ("push", "grasp", "put", "close")},
    demonstrations=[
        _demo(
            "pack the spam can into the drawer",
            ["spam can", "box", "drawer"],
            ["robot.grasp(spam can)", "robot.put(spam can)", "robot.close(drawer)"],
        ),
        _demo(
            "move the box out of the way, then put the salmon can in the drawer",
            ["salmon can", "box", "drawer"],
            [
                "robot.push(box)",
                "robot.grasp(salmon can)",
                "robot.put(salmon can)",
                "robot.close(drawer)",
            ],
        ),
        _demo(
            "push the box aside and store the can",
            ["spam can", "box", "drawer"],
            [
                "robot.push(box)",
                "robot.grasp(spam can)",
                "robot.put(spam can)",
                "robot.close(drawer)",
            ],
        ),
        _demo("shut the drawer", ["salmon can", "box", "drawer"], ["robot.close(drawer)"]),
    ],
)


def _shipped_calibration() -> dict[str, dict[str, float]]:
    if not CALIBRATION_FILE.exists():
        return {}
    robots: dict[str, dict[str, float]] = json.loads(CALIBRATION_FILE.read_text())["robots"]
    return robots


SHIPPED_CALIBRATION = _shipped_calibration()
BUILTIN_ROBOTS = {
    r.name: r.model_copy(update={"threshold": SHIPPED_CALIBRATION.get(r.name, {}).get("threshold")})
    for r in (COOKING, CLEANING, MASSAGING, PICK_AND_PLACE, PLUG_INSERTION, DRAWER_PACKING)
}
