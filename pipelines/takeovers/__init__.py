"""Takeovers: System 1's rollouts on training plans, taken over by the scripted operator
and recorded as extra training episodes (App. B.0.2)."""
