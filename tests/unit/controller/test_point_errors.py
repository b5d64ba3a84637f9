"""The geometry features' point errors, on a recorded demonstration: a socket's pixel lands
on the socket when back-projected onto the plane it was projected from, and centimetres
off on the table plane (which is what camera.py uses: see docs/controller.md)."""

from __future__ import annotations

import numpy as np

from pipelines.vine_data.episode import record_episode
from pipelines.vine_data.plans import plan_demos
from pipelines.vine_eval.point_errors import point_errors


def test_socket_points_are_exact_on_their_plane_and_centimetres_off_on_the_table() -> None:
    plan = plan_demos("plug_insertion", 10)[9]  # a successful 3-socket demonstration
    episode = record_episode(plan, boxes="projection")
    assert episode["outcome"]["status"] == "success"
    errors = point_errors("plug_insertion", [episode], heights=[0.0, 0.03])
    on_table, on_sockets = errors[("insert", "second", 0.0)], errors[("insert", "second", 0.03)]
    assert len(on_sockets) == 3  # every charger's insertion
    assert max(on_sockets) < 1.0  # cm: the socket to a pixel, plus the hole's 4 mm slack
    assert min(on_table) > 2.0
    assert np.all(np.isfinite(errors[("grasp", "goal", 0.0)]))
