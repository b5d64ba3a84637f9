"""Offline pipelines: VINE data generation, takeovers, closed-loop evaluation, the planner
probe and CLARA's evaluation.

A pipeline may import several parts of the platform in one process (the simulator core and
more than one service's engine); nothing in a service, the gateway or `shared` imports a
pipeline (tests/unit/test_import_rules.py).
"""
