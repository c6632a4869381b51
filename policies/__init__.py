"""Hand-coded thesis policies, baselines and learned-agent wrappers."""
