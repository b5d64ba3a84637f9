"""Body keypoint layouts the perception engine reads, by name (a registry: an unknown name
fails with the known ones). Each names the indices of the joints the cues need.

- `coco17`: the COCO 17 keypoints (nose, eyes, ears, shoulders, elbows, wrists, hips,
  knees, ankles), as most 2D-to-3D lifters and OpenPose-style trackers emit them.
- `zed34`: the ZED SDK's BODY_34 (the seed's camera, a ZED 2i with ZED SDK 4.0).

Keypoints are 3D, in metres, in the robot's frame: x forward from the robot, y to its
left, z up, the robot's base at the origin.
"""

from __future__ import annotations

from dataclasses import dataclass

from shared.domain_errors import InvalidInput


@dataclass(frozen=True)
class KeypointLayout:
    name: str
    joints: int
    nose: int
    left_eye: int
    right_eye: int
    left_wrist: int
    right_wrist: int


LAYOUTS: dict[str, KeypointLayout] = {
    "coco17": KeypointLayout(
        "coco17", joints=17, nose=0, left_eye=1, right_eye=2, left_wrist=9, right_wrist=10
    ),
    "zed34": KeypointLayout(
        "zed34", joints=34, nose=27, left_eye=28, right_eye=30, left_wrist=7, right_wrist=14
    ),
}


class UnknownLayout(InvalidInput):
    def __init__(self, name: str) -> None:
        super().__init__(
            f"unknown keypoint layout {name!r}; known: {', '.join(LAYOUTS)}", field="layout"
        )


def get_layout(name: str) -> KeypointLayout:
    try:
        return LAYOUTS[name]
    except KeyError:
        raise UnknownLayout(name) from None
