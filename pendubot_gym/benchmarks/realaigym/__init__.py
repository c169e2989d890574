"""RealAIGym's pendubot protocols, exactly: their scorer (:mod:`.scoring`), their published
leaderboards (:mod:`.leaderboard`) and their simulation and robustness benchmarks, batched through
the kernel (:mod:`.protocol`; their plant: :mod:`pendubot_gym.dynamics.realaigym_params`)."""
