"""Constants that more than one part of the platform must agree on.

The simulator steps at `CONTROL_HZ`, the controller streams and records video at it, and the
datasets are written and read with the same observation convention; keeping them here lets
each service import them without importing another.
"""

from __future__ import annotations

CONTROL_HZ = 20.0
"""Joint-position control rate of every task (ticks per second, section 3.5.1)."""

OBSERVED_BEFORE_ACTION = "before_action"
"""An episode's `observed` mark: its per-tick observations are the ones each action was
chosen on. Recorders of earlier versions stored the state after the action (the task steps
its MuJoCo data in place); the controller's dataset loader shifts those when it reads them."""
