"""The planner's networks: the tiny causal transformer, the pretrained LM with LoRA adapters,
the backbone registry, and the drafter used for speculative decoding."""
