"""The simulator's HTTP-free core: robots, tasks (MJCF beside each), physics and control,
scene graphs, rendering, kinematics, observations and the scripted operators.

The simulator service wraps it; the controller imports it where it must run the same
physics in process; the offline pipelines use it to generate and evaluate. Nothing here
imports FastAPI or another part of the platform except `shared`.
"""
