"""The persona robot's 12 facial expressions (Table 4.1's faces), drawn as emojis.

Section 4.3.5: "Facial expressions are directly displayed on the screen as emojis". Each
face is drawn procedurally with OpenCV into an RGB image (a yellow disc on the dark screen,
eyes, brows and mouth per expression, and a sign where a face alone would be ambiguous:
a book, a question mark, a tick, z's, nodding arrows), so no image files are shipped.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import cv2
import numpy as np

from shared.models.persona import FACES

WIDTH, HEIGHT = 128, 96  # the screen's texture (4:3)
CENTRE = (64, 50)
RADIUS = 42
BACKGROUND = (18, 22, 34)
YELLOW = (255, 206, 58)
DARK = (60, 36, 20)
WHITE = (250, 250, 250)
BLUE = (70, 150, 255)
RED = (220, 40, 40)
PINK = (240, 110, 140)
GREEN = (40, 200, 90)

Canvas = np.ndarray
Painter = Callable[[Canvas], None]


def _disc(img: Canvas, colour: tuple[int, int, int] = YELLOW) -> None:
    cv2.circle(img, CENTRE, RADIUS, colour, -1, cv2.LINE_AA)


def _eyes(img: Canvas, dy: int = -10, r: int = 6, dx: int = 0) -> None:
    for x in (48, 80):
        cv2.circle(img, (x + dx, CENTRE[1] + dy), r, DARK, -1, cv2.LINE_AA)


def _arc(img: Canvas, centre: tuple[int, int], axes: tuple[int, int], a0: int, a1: int) -> None:
    cv2.ellipse(img, centre, axes, 0, a0, a1, DARK, 3, cv2.LINE_AA)


def _happy_eyes(img: Canvas) -> None:
    for x in (48, 80):
        _arc(img, (x, CENTRE[1] - 8), (8, 6), 180, 360)


def _neutral(img: Canvas) -> None:
    _eyes(img)
    cv2.line(img, (50, 70), (78, 70), DARK, 3, cv2.LINE_AA)


def _smile(img: Canvas) -> None:
    _eyes(img)
    _arc(img, (64, 58), (20, 16), 20, 160)


def _cry(img: Canvas) -> None:
    _disc(img, (240, 200, 90))
    for x in (48, 80):
        _arc(img, (x, CENTRE[1] - 10), (8, 5), 0, 180)
        cv2.rectangle(img, (x - 4, CENTRE[1] - 4), (x + 4, CENTRE[1] + 34), BLUE, -1)
    _arc(img, (64, 82), (16, 12), 200, 340)


def _angry(img: Canvas) -> None:
    _disc(img, (240, 110, 60))
    cv2.line(img, (38, 28), (56, 36), DARK, 4, cv2.LINE_AA)
    cv2.line(img, (90, 28), (72, 36), DARK, 4, cv2.LINE_AA)
    _eyes(img, dy=-6, r=5)
    _arc(img, (64, 80), (16, 10), 200, 340)


def _scared(img: Canvas) -> None:
    _disc(img, (200, 210, 120))
    for x in (48, 80):
        cv2.circle(img, (x, CENTRE[1] - 8), 10, WHITE, -1, cv2.LINE_AA)
        cv2.circle(img, (x, CENTRE[1] - 8), 3, DARK, -1, cv2.LINE_AA)
        _arc(img, (x, CENTRE[1] - 24), (9, 4), 180, 360)
    cv2.ellipse(img, (64, 74), (9, 12), 0, 0, 360, DARK, -1, cv2.LINE_AA)


def _star(img: Canvas, centre: tuple[int, int], r: int) -> None:
    angles = np.linspace(-np.pi / 2, 1.5 * np.pi, 11)[:-1]
    radii = np.where(np.arange(10) % 2 == 0, r, r * 0.45)
    points = np.stack(
        [centre[0] + radii * np.cos(angles), centre[1] + radii * np.sin(angles)], axis=1
    )
    cv2.fillPoly(img, [points.astype(np.int32)], RED, cv2.LINE_AA)


def _excited(img: Canvas) -> None:
    for x in (48, 80):
        _star(img, (x, CENTRE[1] - 10), 11)
    cv2.ellipse(img, (64, 66), (20, 16), 0, 0, 180, DARK, -1, cv2.LINE_AA)
    cv2.ellipse(img, (64, 74), (10, 6), 0, 0, 180, PINK, -1, cv2.LINE_AA)


def _reading_book(img: Canvas) -> None:
    _eyes(img, dy=-2, r=4)
    for x in (48, 80):
        cv2.line(img, (x - 8, CENTRE[1] - 12), (x + 8, CENTRE[1] - 12), DARK, 3, cv2.LINE_AA)
    cv2.rectangle(img, (34, 62), (94, 92), (40, 90, 200), -1)
    cv2.rectangle(img, (38, 64), (62, 90), WHITE, -1)
    cv2.rectangle(img, (66, 64), (90, 90), WHITE, -1)
    for y in (70, 76, 82):
        cv2.line(img, (41, y), (59, y), (120, 120, 120), 1)
        cv2.line(img, (69, y), (87, y), (120, 120, 120), 1)


def _confused(img: Canvas) -> None:
    _eyes(img, r=5)
    cv2.line(img, (40, 30), (56, 34), DARK, 3, cv2.LINE_AA)
    _arc(img, (80, 32), (9, 5), 180, 360)
    zigzag = np.array([[48, 72], [56, 66], [64, 74], [72, 66], [80, 72]], np.int32)
    cv2.polylines(img, [zigzag], False, DARK, 3, cv2.LINE_AA)
    cv2.putText(img, "?", (106, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.9, WHITE, 2, cv2.LINE_AA)


def _yes(img: Canvas) -> None:
    _happy_eyes(img)
    _arc(img, (64, 60), (18, 14), 20, 160)
    tick = np.array([[100, 60], [110, 72], [124, 44]], np.int32)
    cv2.polylines(img, [tick], False, GREEN, 5, cv2.LINE_AA)


def _tongue_out(img: Canvas) -> None:
    cv2.circle(img, (48, CENTRE[1] - 10), 6, DARK, -1, cv2.LINE_AA)
    _arc(img, (80, CENTRE[1] - 8), (8, 4), 180, 360)  # a wink
    _arc(img, (64, 62), (20, 10), 10, 170)
    cv2.ellipse(img, (66, 76), (9, 12), 0, 0, 180, PINK, -1, cv2.LINE_AA)
    cv2.line(img, (66, 76), (66, 84), (200, 60, 90), 2, cv2.LINE_AA)


def _yawn(img: Canvas) -> None:
    for x in (48, 80):
        cv2.line(img, (x - 8, CENTRE[1] - 8), (x + 8, CENTRE[1] - 8), DARK, 3, cv2.LINE_AA)
    cv2.ellipse(img, (64, 70), (11, 16), 0, 0, 360, DARK, -1, cv2.LINE_AA)
    for i, (x, y) in enumerate(((100, 34), (110, 22), (118, 12))):
        scale = 0.4 + 0.12 * i
        cv2.putText(img, "z", (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, WHITE, 2, cv2.LINE_AA)


def _nod_head(img: Canvas) -> None:
    _eyes(img, dy=-4, r=5)
    _arc(img, (64, 62), (14, 10), 20, 160)
    for y0, y1 in ((36, 14), (62, 84)):
        cv2.arrowedLine(img, (116, y0), (116, y1), WHITE, 3, cv2.LINE_AA, tipLength=0.4)
        cv2.arrowedLine(img, (12, y0), (12, y1), WHITE, 3, cv2.LINE_AA, tipLength=0.4)


PAINTERS: dict[str, Painter] = {
    "neutral": _neutral,
    "smile": _smile,
    "cry": _cry,
    "angry": _angry,
    "scared": _scared,
    "excited": _excited,
    "reading book": _reading_book,
    "confused": _confused,
    "yes": _yes,
    "tongue out": _tongue_out,
    "yawn": _yawn,
    "nod head": _nod_head,
}
# Faces whose disc is tinted paint it themselves, before their features.
_OWN_DISC = {"cry", "angry", "scared"}


@cache
def _drawn(face: str) -> bytes:
    if face not in PAINTERS:
        raise KeyError(f"unknown face {face!r}; known: {', '.join(FACES)}")
    img = np.full((HEIGHT, WIDTH, 3), BACKGROUND, np.uint8)
    if face not in _OWN_DISC:
        _disc(img)
    PAINTERS[face](img)
    return img.tobytes()


def draw_face(face: str) -> np.ndarray:
    """(HEIGHT, WIDTH, 3) uint8 RGB image of one of `FACES`."""
    return np.frombuffer(_drawn(face), np.uint8).reshape(HEIGHT, WIDTH, 3).copy()


def face_index(face: str) -> int:
    """The face's channel value: its position in `FACES`."""
    if face not in FACES:
        raise KeyError(f"unknown face {face!r}; known: {', '.join(FACES)}")
    return FACES.index(face)
