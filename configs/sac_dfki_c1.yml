# SAC on RealAIGym's pendubot C.1 plant (the comparison's dfki_c1 plant,
# pendubot_gym.evaluation.protocol.PLANTS["dfki_c1"]): 6 N m, 2 ms control, RK4 at 2 ms, no
# friction, RealAIGym's final-state box. RL Zoo format (one top-level key per env id), for
#   python scripts/train.py --algo sac --env pendubot_gym/PendubotSwingUp-v0 --config configs/sac_dfki_c1.yml ...
# Starting point: configs/sac.yml's swing-up (16 envs through the adapter, 4 gradient steps per 16
# transitions, 128x128, observations normalised, whole-circle starts, short training episodes).
# At 2 ms the horizon in steps is 5x longer than at 10 ms, so gamma is raised.
pendubot_gym/PendubotSwingUp-v0:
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
  gamma: 0.995
  tau: 0.01
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[128, 128])"
  env_kwargs:
    params: dfki_c1
    torque_limit: 6.0
    control_dt: 0.002
    sim_dt: 0.002
    upright_region: [0.35, 0.35, 1.0, 1.0]
    friction: none
    init_noise: [3.1416, 3.1416, 1.0, 1.0]
    max_episode_steps: 1000
