"""The subgoal grammar (section 3.4.3): syntactic and scene-graph consistency of proposed
edges, learned from the training edges, and the effects a child must show."""
