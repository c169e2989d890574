# TD3 hyperparameters in the RL Zoo format (one top-level key per env id); drives both
# scripts/train.py --algo td3 and python -m rl_zoo3.train --algo td3 -conf configs/td3.yml.
# Same speed levers as configs/sac.yml: 4 envs, gradient_steps per train_freq, small nets.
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
  gamma: 0.98
  noise_type: normal
  noise_std: 0.1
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
  noise_type: normal
  noise_std: 0.2
  policy_kwargs: "dict(net_arch=[128, 128])"
  env_kwargs:
    init_noise: [3.1416, 3.1416, 1.0, 1.0]

pendubot_gym/PendubotSwingUpRandomized-v0:
  <<: *swingup
