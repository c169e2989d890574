# SAC hyperparameters in the RL Zoo format (one top-level key per env id); drives both
# scripts/train.py --algo sac and python -m rl_zoo3.train --algo sac -conf configs/sac.yml.
# On 2 cores SAC's defaults (one 256x256 gradient step per env step) run at ~60 env-steps/s; the
# levers here: 4 envs, one gradient step per 4 transitions (train_freq 4 per env x 4 envs = 16
# transitions, gradient_steps 4), 64x64 nets.
pendubot_gym/PendubotBalance-v0: &balance
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  learning_rate: !!float 1e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  train_freq: 4
  gradient_steps: 4
  gamma: 0.99
  tau: 0.02
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[64, 64])"

pendubot_gym/PendubotBalanceRandomized-v0:
  <<: *balance

pendubot_gym/PendubotSwingUp-v0: &swingup
  n_timesteps: !!float 6e5
  policy: MlpPolicy
  n_envs: 16
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 1e-3
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  train_freq: 1
  gradient_steps: 4
  gamma: 0.99
  tau: 0.01
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[128, 128])"
  env_kwargs:
    init_noise: [3.1416, 3.1416, 1.0, 1.0]

pendubot_gym/PendubotSwingUpRandomized-v0:
  <<: *swingup
