"""VINE System 1 (section 3.4.4) without HTTP: features, the flow-matching action-chunk
policy with its done head, training, checkpoints and the closed-loop executor."""
