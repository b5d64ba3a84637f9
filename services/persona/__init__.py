"""MASK, the persona service (chapter 4): people's body poses in, persona-consistent motion
and facial expression out."""
