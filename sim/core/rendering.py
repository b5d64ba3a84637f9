"""Offscreen rendering (third-person `scene` camera, `wrist` camera) into PNG or JPEG.

All GL work happens on one dedicated thread: an EGL/OSMesa context is current in one
thread at a time, and renderers are cached per (model, size) because creating one costs
~0.2 s. If no GL backend works, rendering is reported unavailable (503) and everything else
keeps running. A size past the scene's offscreen framebuffer (its MJCF `offwidth` and
`offheight`) is the request's fault, refused before any GL call: one bad request never
marks rendering unavailable for the others, and neither does a camera the task has not.
A task may dress a frame before it is drawn (`Task.prepare_scene`: the persona's face).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
from typing import Literal

import cv2
import mujoco
import numpy as np

from shared.domain_errors import InvalidInput
from sim.core.tasks import load_task
from sim.core.tasks.task import State, Task

log = logging.getLogger(__name__)
Camera = Literal["scene", "wrist"]


class RenderingUnavailable(RuntimeError):
    pass


class RenderTooLarge(InvalidInput):
    """The size asked for does not fit the scene's offscreen framebuffer."""


class NoSuchCamera(InvalidInput):
    """The task's scene has no camera of that name (the persona stage has no wrist)."""


def camera_name(task: Task, camera: str) -> str:
    """The scene's camera behind one of the service's camera names."""
    if camera not in task.cameras:
        known = ", ".join(task.cameras)
        raise NoSuchCamera(
            f"{task.name} has no {camera} camera; it has: {known}", field="query.camera"
        )
    return task.cameras[camera]


def check_render_size(model: mujoco.MjModel, width: int, height: int) -> None:
    limit_w, limit_h = int(model.vis.global_.offwidth), int(model.vis.global_.offheight)
    for name, asked, limit in (("width", width, limit_w), ("height", height, limit_h)):
        if asked > limit:
            raise RenderTooLarge(
                f"{name} {asked} is past this scene's offscreen framebuffer "
                f"({limit_w} x {limit_h})",
                field=f"query.{name}",
            )


class FrameRenderer:
    def __init__(self, max_cached: int = 8) -> None:
        self._executor = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="render")
        self._renderers: dict[tuple[int, int, int], mujoco.Renderer] = {}
        self._max_cached = max_cached
        self._broken: str | None = None
        self._ever_rendered = False

    def _renderer(self, model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
        key = (id(model), width, height)
        if key not in self._renderers:
            if len(self._renderers) >= self._max_cached:
                _, oldest = self._renderers.popitem()
                oldest.close()
            self._renderers[key] = mujoco.Renderer(model, height=height, width=width)
        return self._renderers[key]

    def _render(
        self, state: State, camera: Camera, width: int, height: int, segmentation: bool
    ) -> np.ndarray:
        if self._broken:
            raise RenderingUnavailable(self._broken)
        check_render_size(state.model, width, height)
        task = load_task(state.task)
        camera_id = camera_name(task, camera)
        try:
            renderer = self._renderer(state.model, width, height)
        except Exception as exc:
            if self._ever_rendered:
                # GL worked before: this one renderer failed, not the backend.
                log.warning("renderer creation failed", extra={"error": repr(exc)})
                raise RenderingUnavailable(f"this render failed: {exc}") from exc
            self._broken = f"offscreen rendering unavailable: {exc}"  # no GL backend here
            log.warning("rendering unavailable", extra={"error": repr(exc)})
            raise RenderingUnavailable(self._broken) from exc
        self._ever_rendered = True
        if segmentation:
            renderer.enable_segmentation_rendering()
        try:
            renderer.update_scene(state.data, camera=camera_id)
            task.prepare_scene(state, renderer.scene)
            return renderer.render().copy()
        finally:
            if segmentation:
                renderer.disable_segmentation_rendering()

    async def rgb(self, state: State, camera: Camera, width: int, height: int) -> np.ndarray:
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(
            self._executor, self._render, state, camera, width, height, False
        )

    async def segmentation(
        self, state: State, camera: Camera, width: int, height: int
    ) -> np.ndarray:
        """(H, W, 2): object id and object type per pixel (-1 for background)."""
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(
            self._executor, self._render, state, camera, width, height, True
        )

    def _free(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def close(self) -> None:
        """Free the GL contexts on the thread that owns them, then stop it."""
        self._executor.submit(self._free).result()
        self._executor.shutdown(wait=True)


_process_renderer: FrameRenderer | None = None


def process_renderer() -> FrameRenderer:
    """The one renderer of this process: GL contexts are tied to its thread."""
    global _process_renderer
    if _process_renderer is None:
        _process_renderer = FrameRenderer()
    return _process_renderer


def encode(image: np.ndarray, fmt: Literal["png", "jpeg"], quality: int = 85) -> bytes:
    bgr = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    params = [cv2.IMWRITE_JPEG_QUALITY, quality] if fmt == "jpeg" else []
    ok, buffer = cv2.imencode(".jpg" if fmt == "jpeg" else ".png", bgr, params)
    if not ok:
        raise RuntimeError("image encoding failed")
    return buffer.tobytes()
