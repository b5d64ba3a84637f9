"""Text forms the planner reads and writes: the word-level tokenizer, scene deltas (the world
model's output) and the token sequences of the three heads (App. B.1)."""
