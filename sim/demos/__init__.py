"""Scripted teleoperation and the mixed-quality demonstration datasets (App. B.0.2)."""
