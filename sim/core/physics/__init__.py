"""Physics plumbing shared by every task: the control loop and the action limits."""
