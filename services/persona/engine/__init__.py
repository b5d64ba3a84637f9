"""The persona service's domain core, no HTTP: keypoint layouts, the perception engine
(cues and curiosity per tracked person, section 4.3.3)."""
