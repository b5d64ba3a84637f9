"""VINE System 2: the failure-aware tree-search planner (section 3.4.3, Algorithm 1, App. B)."""
