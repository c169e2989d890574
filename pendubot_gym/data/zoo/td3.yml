# TD3 hyperparameters in the RL Zoo format (one top-level key per env id); drives both
# scripts/train.py --algo td3 and python -m rl_zoo3.train --algo td3 -conf <this file>.
# Same speed levers as sac.yml: several envs, gradient_steps per train_freq, small nets (the
# balance entries, 4 envs x train_freq 4 per gradient_steps 4 and 64x64, are only smoke-tested).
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

# The shipped swing-up (models/td3_PendubotSwingUp-v0) is this run's best periodic evaluation
# (best_model.zip, 3e5 steps): 100 % of 100 episodes (seeds 0-99), median swing-up 1.16 s. The
# run: 16 envs through the adapter, 16 transitions per 4 gradient steps (522 env-steps/s over
# the run, 6e5 steps in 19 min, with a second TD3 job on the cores for 15 of them), whole-circle
# starts, 2 s training episodes (max_episode_steps 200), normalised observations. Its periodic returns: 329, 317, 460, 551,
# 1808, 1830 (3e5), 1813, then falling to 1231 at 6e5; the final model: 0 % (near upright with a
# speed oscillation outside the upright box). Tried: 10 s episodes, noise 0.2, constant 1e-3:
# "shoulder up, elbow hanging" (return ~310) for 3e5 steps; with 2 s episodes and those: best
# 1786 at 5.5e5 (63 % of 100, the same oscillation), final 0 %; this entry (noise 0.1, lin_1e-3)
# with --seed 1: returns 1768 at 2.5e5, then 896-1559 (stopped at 4e5).
pendubot_gym/PendubotSwingUp-v0: &swingup
  n_timesteps: !!float 6e5
  policy: MlpPolicy
  n_envs: 16
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: lin_1e-3
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  train_freq: 1
  gradient_steps: 4
  gamma: 0.99
  tau: 0.01
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
  env_kwargs:
    init_noise: [3.1416, 3.1416, 1.0, 1.0]
    max_episode_steps: 200

pendubot_gym/PendubotSwingUpRandomized-v0:
  <<: *swingup
