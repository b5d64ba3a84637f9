"""Training of the three heads (App. B.1): the objective with the expectile value loss (Eq.
3.5), configuration, resumable state and held-out evaluation."""
