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
  <<: *balance
  n_timesteps: !!float 5e5
  buffer_size: 500000
  learning_starts: 10000
  gamma: 0.99
  policy_kwargs: "dict(net_arch=[128, 128])"

pendubot_gym/PendubotSwingUpRandomized-v0:
  <<: *swingup
