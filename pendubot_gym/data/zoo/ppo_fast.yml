# Fast PPO swing-up recipes in the RL Zoo format, tuned for training wall time on 2 CPU cores
# (pendubot benchmark training; docs/performance.md#training-time): many envs on the batched
# adapter, short rollouts, large minibatches, few epochs.
pendubot_gym/PendubotSwingUp-v0: &swingup
  n_timesteps: !!float 1.5e6
  policy: MlpPolicy
  n_envs: 64
  normalize: true
  n_steps: 128
  batch_size: 2048
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 5
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
  env_kwargs:
    init_noise: [3.1416, 3.1416, 1.0, 1.0]

pendubot_gym/PendubotSwingUpRandomized-v0:
  <<: *swingup
