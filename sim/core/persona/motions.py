"""The 13 motions of MASK's action library (Table 4.1), as keyframes in joint space.

Section 4.3.5 retargets recorded human demonstrations; we have none, so each motion is
authored as a few keyframes (time in s, pose) that read as what the motion names: the
arm raised high and swept for a big wave, the forearm up and swung for a small one, the
hands over the eyes for crying, and so on. Every motion starts and ends at rest, so motions
chain without a jump; the action library interpolates them smoothly at 20 Hz, adds the
seven waist yaws and checks them for limits and self-collision.
"""

from __future__ import annotations

import numpy as np

from sim.core.persona.poses import REST, Arm, pose

Keyframes = list[tuple[float, np.ndarray]]


def _alternate(start: float, period: float, a: np.ndarray, b: np.ndarray, n: int) -> Keyframes:
    """n keyframes from `start`, `period` apart, alternating a, b, a, ..."""
    return [(start + i * period, a if i % 2 == 0 else b) for i in range(n)]


def wave_hand_big() -> Keyframes:
    up = Arm(out=2.35, bend=0.5, raise_=0.25)
    wide, narrow = Arm(out=2.0, bend=0.45, raise_=0.25), Arm(out=2.7, bend=0.6, raise_=0.25)
    sway = [pose(wide, Arm(), head_tilt=0.1), pose(narrow, Arm(), head_tilt=-0.05)]
    return [
        (0.0, REST),
        (1.0, pose(up, Arm())),
        *_alternate(1.4, 0.45, sway[0], sway[1], 3),
        (2.75, pose(up, Arm())),
        (3.9, REST),
    ]


def wave_hand_small() -> Keyframes:
    up = Arm(out=0.35, raise_=0.25, bend=2.2)
    left, right = (
        Arm(out=0.35, raise_=0.25, bend=2.2, twist=0.4),
        Arm(out=0.35, raise_=0.25, bend=2.2, twist=-0.3),
    )
    return [
        (0.0, REST),
        (0.9, pose(up, Arm(), head_tilt=0.08)),
        *_alternate(1.25, 0.38, pose(left, Arm()), pose(right, Arm()), 4),
        (2.85, pose(up, Arm())),
        (3.75, REST),
    ]


def look_around() -> Keyframes:
    return [
        (0.0, REST),
        (0.3, REST),
        (1.2, pose(look=0.8, tilt=-0.05, nod=-0.05)),
        (1.5, pose(look=0.8, tilt=-0.05, nod=-0.05)),
        (2.9, pose(look=-0.8, tilt=0.05, nod=-0.05)),
        (3.2, pose(look=-0.8, tilt=0.05, nod=-0.05)),
        (3.9, REST),
    ]


def attract_to_come_closer() -> Keyframes:
    open_hand = Arm(raise_=0.95, out=0.2, bend=0.5, wrist_roll=-0.9)
    curled = Arm(raise_=0.95, out=0.2, bend=1.5, wrist_roll=-0.9, wrist_pitch=-0.5)
    return [
        (0.0, REST),
        (0.7, pose(open_hand, Arm(), lean=0.08)),
        *_alternate(1.2, 0.5, pose(curled, Arm(), lean=0.1), pose(open_hand, Arm(), lean=0.08), 4),
        (3.2, REST),
    ]


def small_bow() -> Keyframes:
    hands = Arm(raise_=0.15, out=0.05, bend=0.25)
    return [
        (0.0, REST),
        (0.4, pose(hands)),
        (1.3, pose(hands, lean=0.45, nod=0.22)),
        (1.8, pose(hands, lean=0.45, nod=0.22)),
        (2.7, pose(hands)),
        (3.0, REST),
    ]


def cry() -> Keyframes:
    eyes = Arm(raise_=0.75, out=0.35, twist=0.55, bend=2.25)
    sob = Arm(raise_=0.85, out=0.35, twist=0.55, bend=2.3)
    return [
        (0.0, REST),
        (0.9, pose(eyes, lean=0.15, nod=0.25)),
        *_alternate(
            1.3, 0.35, pose(sob, lean=0.2, nod=0.26, tilt=0.05), pose(eyes, lean=0.15, nod=0.22), 5
        ),
        (3.6, REST),
    ]


def push_away() -> Keyframes:
    near = Arm(raise_=0.7, out=0.25, bend=1.7, wrist_pitch=-0.6)
    far = Arm(raise_=1.35, out=0.2, bend=0.3, wrist_pitch=-1.0)
    return [
        (0.0, REST),
        (0.7, pose(near, lean=0.05)),
        (1.5, pose(far, lean=-0.1)),
        (2.2, pose(near, lean=0.05)),
        (3.0, pose(far, lean=-0.1)),
        (3.9, REST),
    ]


def hide_away() -> Keyframes:
    shield = Arm(raise_=1.25, out=0.5, twist=0.3, bend=2.0)
    hidden = pose(shield, lean=-0.25, tilt=-0.12, look=0.7, nod=0.15)
    return [
        (0.0, REST),
        (0.9, hidden),
        (1.4, pose(shield, lean=-0.28, tilt=-0.15, look=0.8, nod=0.2)),
        (2.6, hidden),
        (3.4, REST),
    ]


def read_book() -> Keyframes:
    book = Arm(raise_=0.55, out=0.2, twist=0.45, bend=1.45)
    turning = Arm(raise_=0.65, out=0.3, twist=0.05, bend=1.45, wrist_twist=0.6)
    reading = pose(book, lean=0.1, nod=0.26)
    return [
        (0.0, REST),
        (0.8, reading),
        (1.6, pose(book, lean=0.1, nod=0.26, look=0.1)),
        (2.2, pose(turning, book, lean=0.1, nod=0.26)),
        (2.8, pose(book, lean=0.1, nod=0.26, look=-0.1)),
        (3.2, reading),
        (3.9, REST),
    ]


def standstill() -> Keyframes:
    breathe_in = pose(Arm(out=0.12, bend=0.32), lean=-0.03, nod=-0.04)
    breathe_out = pose(Arm(out=0.1, bend=0.28), lean=0.02, nod=0.04)
    return [(0.0, REST), (0.8, breathe_in), (1.6, breathe_out), (2.4, breathe_in), (3.0, REST)]


def yawn() -> Keyframes:
    stretch = Arm(raise_=2.7, out=0.6, bend=0.3)
    return [
        (0.0, REST),
        (1.4, pose(stretch, lean=-0.15, nod=-0.25)),
        (2.1, pose(stretch, lean=-0.18, nod=-0.26, tilt=0.05)),
        (3.6, REST),
    ]


def teasing() -> Keyframes:
    ears = Arm(out=1.1, raise_=0.2, bend=2.0, twist=-1.5)
    wag_a, wag_b = (
        Arm(out=1.1, raise_=0.2, bend=2.0, twist=-1.5, wrist_pitch=0.4),
        Arm(out=1.1, raise_=0.2, bend=2.0, twist=-1.5, wrist_pitch=-0.4),
    )
    return [
        (0.0, REST),
        (0.8, pose(ears, tilt=0.05)),
        *_alternate(
            1.15, 0.38, pose(wag_a, head_tilt=0.15, tilt=0.06), pose(wag_b, head_tilt=-0.15), 4
        ),
        (2.6, pose(ears)),
        (3.4, REST),
    ]


def cross_arms() -> Keyframes:
    right = Arm(raise_=0.3, out=0.3, twist=0.9, bend=2.1)
    left = Arm(raise_=0.5, out=0.3, twist=1.3, bend=1.8)
    crossed = pose(right, left, lean=-0.05, nod=-0.06)
    return [
        (0.0, REST),
        (1.0, crossed),
        (2.0, pose(right, left, lean=-0.06, nod=-0.08, head_tilt=0.12)),
        (2.5, crossed),
        (3.3, REST),
    ]


KEYFRAMES = {
    "wave hand big": wave_hand_big,
    "wave hand small": wave_hand_small,
    "look around": look_around,
    "attract to come closer": attract_to_come_closer,
    "small bow": small_bow,
    "cry": cry,
    "push away": push_away,
    "hide away": hide_away,
    "read book": read_book,
    "standstill": standstill,
    "yawn": yawn,
    "teasing": teasing,
    "cross arms": cross_arms,
}
