"""Scripted people for the persona robot: keypoint streams of the situations MASK's study
looks at (section 4.4), seeded, with sensor noise and dropped frames."""
