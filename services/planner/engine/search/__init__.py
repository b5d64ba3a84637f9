"""Algorithm 1: batched tree search over scene-graph subgoals, with the learned value, the
decoding of edges and children, and the rule that picks the plan."""
