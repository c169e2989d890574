# PPO swing-up recipes tuned for training wall time on 2 CPU cores (pendubot benchmark training,
# docs/performance.md#training-time). Against configs/ppo.yml: 64 envs on the batched adapter with
# 128-step rollouts (the same 8192 transitions a rollout), 64x64 nets (a gradient step about a third
# of the 128x128 one's cost: gradient updates are about two thirds of a training's wall time, env
# stepping about 3 %), learning rate 1e-3 decaying linearly. Starts over the whole circle as there;
# evaluate on the plain id (--eval-env-kwargs '{}').
pendubot_gym/PendubotSwingUp-v0: &swingup
  n_timesteps: !!float 1.5e6
  policy: MlpPolicy
  n_envs: 64
  normalize: true
  n_steps: 128
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_1e-3
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-0.5)"
  env_kwargs:
    init_noise: [3.1416, 3.1416, 1.0, 1.0]

pendubot_gym/PendubotSwingUpRandomized-v0:
  <<: *swingup
