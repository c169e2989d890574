# PPO hyperparameters in the RL Zoo format: one top-level key per env id. The same file drives
#   python scripts/train.py --algo ppo --env <id> (the default --config)
#   python -m rl_zoo3.train --algo ppo --env <id> --gym-packages pendubot_gym -conf <this file>
# Tuned for 2 shared CPU cores: 8-16 envs, small nets; PPO runs at ~1,000-9,000 env-steps/s here
# depending on the load (batched adapter or DummyVecEnv).
pendubot_gym/PendubotBalance-v0: &balance
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_envs: 8
  normalize: true
  n_steps: 256
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

# The shipped balance policy (models/ppo_PendubotBalanceRandomized-v0): default reward, 16 envs,
# 128x128, linear learning-rate decay (steadies the final policy; without it the evaluations swing
# between ~85 % and 100 %). Tried and not kept: reward_weights {upright: 5, velocity: 0.01,
# fallen: 100} with 64x64 (87 % of 100 episodes after 1M steps); init_noise [0.3, 0.3, 0.5, 0.5]
# (evaluations still swinging at 1.2M steps, stopped).
pendubot_gym/PendubotBalanceRandomized-v0:
  <<: *balance
  n_timesteps: !!float 1.5e6
  n_envs: 16
  n_steps: 512
  batch_size: 1024
  learning_rate: lin_3e-4
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"

# Swing-up from hanging (pure learner: swing up and balance). Trained from random starts over the
# whole circle (env_kwargs.init_noise) so that it also sees the top early; evaluate on the plain id
# (scripts/train.py --eval-env-kwargs '{}'). From hanging-only starts PPO settles in ~1M steps on
# "shoulder up, elbow spinning" (return ~600 of ~2000).
pendubot_gym/PendubotSwingUp-v0: &swingup
  n_timesteps: !!float 1.5e6
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  n_steps: 512
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
  env_kwargs:
    init_noise: [3.1416, 3.1416, 1.0, 1.0]

pendubot_gym/PendubotSwingUpRandomized-v0:
  <<: *swingup

# The C.1 friction scenario (RealAIGym's C.1 rig, identified friction on both joints x log-U[0.5, 2],
# 2 ms). Shipped as the learned swing-up of the extended hybrid (policy spec
# "extended-hybrid:models/ppo_PendubotC1SwingUpFriction-v0"): the extended reference hands over
# from it to its rigid swing-up once the energy is within 1 J of the top, which this policy
# reaches in about 0.2 s (it pumps hard). On its own it swings the arm round and never balances
# (0 % of 100 episodes after 5e5 steps, 11.5 min here; 0 % after 3e5 in a trial run). The hybrid:
# 100 % of 100 (models/ppo_PendubotC1SwingUpFriction-v0/evaluation_extended_hybrid.json).
pendubot_gym/PendubotC1SwingUpFriction-v0:
  n_timesteps: !!float 5e5
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  n_steps: 512
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
