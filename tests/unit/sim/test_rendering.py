"""One bad render request is refused alone: it never marks rendering unavailable for the
requests after it (a size past the framebuffer once broke every render of the process)."""

from __future__ import annotations

import pytest

from sim.core.rendering import FrameRenderer, RenderingUnavailable, RenderTooLarge
from sim.core.tasks import load_task


async def test_a_size_past_the_framebuffer_is_refused_and_rendering_goes_on() -> None:
    state = load_task("plug_insertion").reset(0)
    renderer = FrameRenderer()
    try:
        with pytest.raises(RenderTooLarge) as refused:
            await renderer.rgb(state, "scene", 320, 481)
        assert refused.value.field == "query.height" and "640 x 480" in refused.value.message
        try:
            image = await renderer.rgb(state, "scene", 96, 72)
        except RenderingUnavailable:
            pytest.skip("no offscreen GL backend on this machine")
        assert image.shape == (72, 96, 3)
        with pytest.raises(RenderTooLarge):
            await renderer.segmentation(state, "scene", 641, 240)
        assert (await renderer.segmentation(state, "scene", 64, 48)).shape[:2] == (48, 64)
    finally:
        renderer.close()
