# SAC hyperparameters in the RL Zoo format (one top-level key per env id); drives both
# scripts/train.py --algo sac and python -m rl_zoo3.train --algo sac -conf <this file>.
# On 2 cores SAC's defaults (one 256x256 gradient step per env step) run at ~60 env-steps/s; the
# levers here: several envs, one gradient step per 4 transitions, small nets. The balance entries
# (4 envs, train_freq 4 per env x 4 envs = 16 transitions, gradient_steps 4, 64x64) are only
# smoke-tested.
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

# The shipped swing-up (models/sac_PendubotSwingUp-v0): 16 envs through the batched adapter,
# train_freq 1 x 16 envs = 16 transitions per 4 gradient steps (~330 env-steps/s at a load
# average of 6-8 on 2 cores, 10 min), observations normalised (not rewards), starts over the whole
# circle as for PPO and 2 s training episodes (env_kwargs.max_episode_steps 200; SB3 bootstraps
# the truncation): many more starts near the top per step. Evaluate on the plain id
# (--eval-env-kwargs '{}'). Measured: 100 % of 100 episodes (seeds 0-99) after 2e5 steps (the
# periodic evaluation's return 287, 322, 643, 1766 at 50k..200k). Tried first: the same with 10 s
# episodes settled by 2e5 steps on "shoulder up, elbow hanging" (qa = pi/2, qu = pi, return ~315).
pendubot_gym/PendubotSwingUp-v0: &swingup
  n_timesteps: !!float 2e5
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
    max_episode_steps: 200

pendubot_gym/PendubotSwingUpRandomized-v0:
  <<: *swingup
