"""Training learners and controllers:

* :mod:`~pendubot_gym.training.zoo` -- RL Zoo hyperparameter files: find, read, check, split into
  settings and the algorithm's arguments (schedules, action noise);
* :mod:`~pendubot_gym.training.train` -- one SB3 run from a zoo entry and its ``record.json``
  (``pendubot train``; the sweep's cells);
* :mod:`~pendubot_gym.training.sweep` -- seeds x algorithms x settings on Optuna;
* :mod:`~pendubot_gym.training.trajopt` and :mod:`~pendubot_gym.training.tracker` -- the swing-up
  optimised for RealAIGym's leaderboard and the tracking controller shipped from it;
* :mod:`~pendubot_gym.training.residual` and :mod:`~pendubot_gym.training.residual_ppo` -- the
  residual's training env and its PPO training.
"""
