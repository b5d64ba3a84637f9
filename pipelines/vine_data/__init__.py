"""VINE data generation: the mixed-quality demonstration datasets (App. B.0.2)."""
