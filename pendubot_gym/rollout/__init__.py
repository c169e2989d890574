"""Running policies on envs: the batched rollout loop, success rules and trajectory metrics."""
