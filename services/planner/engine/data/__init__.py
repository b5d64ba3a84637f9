"""The planner's training data: D_sys2 transitions read from the demonstrations, and the name
dropout and aliasing that let it write names it never saw."""
