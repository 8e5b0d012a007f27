"""Sessions with a person giving feedback: lerobot-orpa-record and lerobot-orpa-rollout around lerobot's own
record loop and rollout strategies, the feedback columns they add to lerobot's datasets, and the inference
engine that hands the feedback to a policy (docs/human_in_the_loop.md)."""
