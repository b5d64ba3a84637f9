"""The screen on the persona robot's head: 12 thin screens in one place, each with its own
texture (one face of `FACES`), of which a frame shows exactly one.

Which face is shown is the session's state (the action's last component), not the model's:
compiled models are shared by every session of a config, so the face cannot live in
`geom_rgba`. A frame is dressed instead: after `update_scene`, the screens of the other
faces are moved out of the scene (`show_face`), on the one thread that renders.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from shared.models.persona import FACES
from sim.core.persona.faces import HEIGHT, WIDTH, draw_face

SCREEN_HALF = (0.0015, 0.068, 0.051)  # thickness, half width, half height (m): 4:3
HIDDEN = np.array([0.0, 0.0, -100.0])


def screen_name(face: str) -> str:
    return "screen_" + face.replace(" ", "_")


def add_face_screens(
    spec: mujoco.MjSpec, head: mujoco.MjsBody, x: float, z: float
) -> tuple[str, ...]:
    """Add the 12 textured screens to `head`, facing +x at (x, 0, z); their geom names."""
    names = []
    for face in FACES:
        name = screen_name(face)
        texture = spec.add_texture(
            name=name,
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            width=WIDTH,
            height=HEIGHT,
            nchannel=3,
        )
        texture.data = draw_face(face).tobytes()
        material = spec.add_material(name=name, emission=0.6, specular=0.1)
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
        head.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(SCREEN_HALF),
            pos=[x, 0.0, z],
            material=name,
            contype=0,
            conaffinity=0,
            density=0.0,
            group=1,
        )
        names.append(name)
    return tuple(names)


def show_face(scene: mujoco.MjvScene, screen_geoms: Sequence[int], face: int) -> None:
    """Keep the screen of face index `face` in the frame; move the others out of sight."""
    hidden = {g for i, g in enumerate(screen_geoms) if i != face}
    geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
    for i in range(scene.ngeom):
        geom = scene.geoms[i]
        if geom.objtype == geom_type and geom.objid in hidden:
            geom.pos[:] = HIDDEN
