"""The perception engine (section 4.3.3): tracked people's 3D keypoints, frame by frame, in;
each person's five cues and curiosity score (Eq. 4.4) out.

People are tracked by the ids the pose tracker gives them: a new id starts a track, and a
track not seen for `forget_s` is dropped (the person left). Each cue changes only when its
new value has held for `hold_s` (hysteresis: a hand at nose height, a head turning, must not
make the cue flicker frame to frame). A frame is checked whole before it changes anything:
a bad one is refused (a domain error naming the field) and every track is as it was.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from services.persona.engine import cues
from services.persona.engine.keypoint_layouts import KeypointLayout, get_layout
from shared.domain_errors import InvalidInput
from shared.models.persona import Observation
from shared.settings.persona import PerceptionSettings


class BadPoseFrame(InvalidInput):
    """A frame the engine cannot read: wrong joint count, non-finite values, time going back."""


@dataclass(frozen=True)
class PersonReading:
    """One person in one frame, as the behaviour selection reads them."""

    id: int
    observation: Observation
    curiosity: float  # Phi(p), Eq. 4.4
    heading_rad: float  # the person's bearing in the robot frame (0 straight ahead, + left)
    distance_m: float
    gaze: float  # g(p), a cosine
    hand_speeds_m_s: tuple[float, float]  # left, right: mean, relative to the head
    approach_m_s: float  # towards the robot, positive
    seen_s: float  # since the track began


@dataclass
class _Debounced:
    """A cue's shown value, switched only after a new raw value holds for `hold_s`."""

    value: Any
    candidate: Any = None
    since: float = 0.0

    def update(self, raw: Any, t: float, hold_s: float) -> Any:
        if raw == self.value:
            self.candidate = None
        elif raw != self.candidate:
            self.candidate, self.since = raw, t
        elif t - self.since >= hold_s:
            self.value, self.candidate = raw, None
        return self.value


@dataclass
class _Track:
    first_seen: float
    last_seen: float
    noses: deque[tuple[float, np.ndarray]] = field(default_factory=deque)
    wrists: deque[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=deque)
    shown: dict[str, _Debounced] = field(default_factory=dict)


class PerceptionEngine:
    def __init__(self, settings: PerceptionSettings | None = None) -> None:
        self.settings = settings or PerceptionSettings()
        self.tracks: dict[int, _Track] = {}
        self.last_t: float | None = None

    def _checked(
        self, t: float, layout: KeypointLayout, people: Mapping[int, Any]
    ) -> dict[int, np.ndarray]:
        if not math.isfinite(t):
            raise BadPoseFrame("the frame's time must be a finite number", field="t")
        if self.last_t is not None and t < self.last_t:
            raise BadPoseFrame(
                f"time went back: {t} after {self.last_t} (frames must come in order)", field="t"
            )
        checked = {}
        for person, raw in people.items():
            where = f"people.{person}.keypoints"
            try:
                keypoints = np.asarray(raw, dtype=np.float64)
            except (TypeError, ValueError):
                raise BadPoseFrame("keypoints must be numbers", field=where) from None
            if keypoints.shape != (layout.joints, 3):
                raise BadPoseFrame(
                    f"layout {layout.name} has {layout.joints} joints of 3 coordinates; "
                    f"got shape {list(keypoints.shape)}",
                    field=where,
                )
            if not np.isfinite(keypoints).all():
                raise BadPoseFrame("keypoints contain NaN or infinite values", field=where)
            checked[int(person)] = keypoints
        return checked

    def update(self, t: float, layout_name: str, people: Mapping[int, Any]) -> list[PersonReading]:
        """One frame at time `t` (seconds): person id -> (J, 3) keypoints of the layout.
        Returns a reading for every person in the frame, by id."""
        layout = get_layout(layout_name)
        checked = self._checked(t, layout, people)
        self.last_t = t
        s = self.settings
        for person in [p for p, tr in self.tracks.items() if t - tr.last_seen > s.forget_s]:
            del self.tracks[person]
        return [
            self._read(person, keypoints, t, layout)
            for person, keypoints in sorted(checked.items())
        ]

    def _read(
        self, person: int, keypoints: np.ndarray, t: float, layout: KeypointLayout
    ) -> PersonReading:
        s = self.settings
        track = self.tracks.get(person)
        if track is None:
            track = self.tracks[person] = _Track(first_seen=t, last_seen=t)
        track.last_seen = t
        nose = keypoints[layout.nose]
        track.noses.append((t, nose))
        while track.noses and t - track.noses[0][0] > s.approach_window_s:
            track.noses.popleft()
        # Hands relative to the head (a person walking carries their hands along, and that is
        # not waving), their mean speed over a short window: a wave swings back and forth,
        # slowing to nothing twice a cycle, and a per-frame speed would flicker with it.
        track.wrists.append(
            (t, keypoints[layout.left_wrist] - nose, keypoints[layout.right_wrist] - nose)
        )
        while track.wrists and t - track.wrists[0][0] > s.wave_window_s:
            track.wrists.popleft()
        speeds = cues.mean_speeds(list(track.wrists))
        distance = cues.floor_distance(nose)
        gaze = cues.gaze_cosine(keypoints, layout, np.asarray(s.robot_head, dtype=np.float64))
        approach = cues.approach_speed(list(track.noses), s.approach_window_s)
        hands = cues.raised_hands(keypoints, layout)
        raw = {
            "hands": hands,
            "distance": "close" if distance < s.distance_threshold_m else "far",
            "gaze": "gaze" if gaze > s.gaze_threshold else "no gaze",
            "hand_motion": "waving" if max(speeds) > s.wave_speed_m_s else "not waving",
            "approach": (
                "approach"
                if approach > s.approach_speed_m_s
                else "leave"
                if approach < -s.approach_speed_m_s
                else "static"
            ),
        }
        shown = {}
        for cue, value in raw.items():
            if cue not in track.shown:
                track.shown[cue] = _Debounced(value)  # a new person shows what is seen
            shown[cue] = track.shown[cue].update(value, t, s.hold_s)
        w = s.weights
        seen = t - track.first_seen
        curiosity = cues.habituation(seen, s.habituation_s) * (
            w.distance * math.hypot(*nose)
            + w.hands * hands
            + w.hand_speed * sum(speeds)
            + w.gaze * gaze
            + w.approach * approach
        )
        return PersonReading(
            id=person,
            observation=Observation(**shown),
            curiosity=curiosity,
            heading_rad=math.atan2(float(nose[1]), float(nose[0])),
            distance_m=distance,
            gaze=gaze,
            hand_speeds_m_s=speeds,
            approach_m_s=approach,
            seen_s=seen,
        )
