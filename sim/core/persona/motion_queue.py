"""The stage's upcoming actions for a chosen state: the limit-aware in-between from the last
commanded joint targets into a motion at a waist yaw, then the motion, repeated while the
state holds; the face channel on every row. What drives the persona robot (the persona
service over the action stream, the video pipeline offline) takes actions from it tick by
tick and sets a new (motion, face, yaw) whenever the behaviour selection changes one."""

from __future__ import annotations

import numpy as np

from sim.core.persona.action_library import ActionLibrary
from sim.core.persona.faces import face_index


class MotionQueue:
    def __init__(self, library: ActionLibrary, target: np.ndarray | None = None) -> None:
        self.library = library
        self.target = (library.robot.home if target is None else np.asarray(target)).astype(
            np.float64
        )
        self.motion: str | None = None
        self.face = 0
        self.yaw_index = 3
        self.queue = np.zeros((0, len(self.target) + 1))

    def set(self, motion: str, face: str, yaw_index: int) -> bool:
        """Play `motion` with `face` at `yaw_index` from now; False when that is already what
        plays (the queue is kept, so a motion is not restarted by an unchanged decision)."""
        if (motion, face_index(face), yaw_index) == (self.motion, self.face, self.yaw_index):
            return False
        self.motion, self.face, self.yaw_index = motion, face_index(face), yaw_index
        self.queue = self.library.actions(self.target, motion, yaw_index, self.face)
        return True

    def take(self, count: int) -> np.ndarray:
        """The next `count` actions (joint targets, then the face)."""
        if self.motion is None:
            raise RuntimeError("set a motion before taking actions")
        while len(self.queue) < count:
            again = self.library.trajectory(self.motion, self.yaw_index)
            face = np.full((len(again), 1), float(self.face))
            self.queue = np.concatenate([self.queue, np.hstack([again, face])])
        taken, self.queue = self.queue[:count], self.queue[count:]
        if len(taken):
            self.target = taken[-1, :-1].copy()
        return taken
