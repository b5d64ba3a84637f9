"""An execution's video: the camera frames the simulator attached to the execution's
chunks (one per executed chunk prefix, `execute_steps` ticks apart), captioned with the
tick, written as an mp4."""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2
import numpy as np

from shared.conventions import CONTROL_HZ
from shared.problem import ProblemError


def frames_to_mp4(frames: list[tuple[int, bytes]], execute_steps: int) -> bytes:
    if not frames:
        raise ProblemError(404, "this execution recorded no frames (options.record_video)")
    images = []
    for _, jpeg in frames:
        image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise ProblemError(500, "a recorded frame is not a readable JPEG")
        images.append(image)
    height, width = images[0].shape[:2]
    fps = CONTROL_HZ / max(1, execute_steps)  # real time
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "execution.mp4"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, (width, height))
        for (tick, _), image in zip(frames, images, strict=True):
            cv2.putText(
                image,
                f"tick {tick}",
                (6, 16),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.45,
                (255, 255, 255),
                1,
                cv2.LINE_AA,
            )
            writer.write(image)
        writer.release()
        return path.read_bytes()
