"""Scripted teleoperation: the operators that demonstrate and take over (App. B.0.2)."""
