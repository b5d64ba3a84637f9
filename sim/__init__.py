"""The MuJoCo simulator service: robots, tasks, sessions, WebSocket action streams, renders
and the scripted demonstrations (issue #3).

Offscreen rendering needs a GL backend chosen before MuJoCo is imported: EGL by default
(renders through Mesa on a CPU-only machine); set MUJOCO_GL=osmesa or disable to change it.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
