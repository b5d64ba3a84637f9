"""One router per resource of the simulator API."""
