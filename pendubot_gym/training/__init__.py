"""Training learners: RL Zoo-format configs to SB3 runs, sweeps, the residual's env and trajectory
optimisation."""
