# SAC on RealAIGym's pendubot C.1 plant (the comparison's dfki_c1 plant,
# pendubot_gym.benchmarks.comparison.PLANTS["dfki_c1"]: dfki_c1 parameters, 6 N m, 2 ms control, RK4
# at 2 ms, no friction, RealAIGym's final-state box (0.35, 0.35 rad, 1, 1 rad/s)), in the RL Zoo
# format (one top-level key per env id). The shipped models/sac_dfki_c1_PendubotSwingUp-v0:
#   python scripts/train.py --algo sac --env pendubot_gym/PendubotSwingUp-v0 \
#     --config configs/sac_dfki_c1.yml --seed 0 --out runs/sac_dfki_c1 --vec-env adapter \
#     --eval-env-kwargs '<the plant kwargs, init_noise 0.0, max_episode_steps 5000>' ...
# the shipped sac config's swing-up recipe (16 envs through the adapter, 4 gradient steps per 16
# transitions, 128x128, observations normalised, whole-circle starts, 2 s training episodes) on
# the plant's parameters, torque limit, RK4 step, friction and box, but TRAINED AT 10 ms CONTROL
# (control_dt 0.01, 5 RK4 steps of 2 ms, torque held; 200 steps = 2 s; gamma 0.99 = a 1 s
# horizon): the policy is a feedback law of the state, evaluated on the plant at 2 ms.
# Measured (seed 0, load ~2 on 2 cores, 660 env-steps/s, 5 min for 2e5 steps): on the plant
# (scripts/evaluate.py --hold 0, 5000 steps at 2 ms, start hanging at rest) 100 % of 100 episodes,
# in the box from 0.75 s, at rest by ~2 s at (qa - pi/2, qu) = (-0.22, +0.22) rad (link 2 vertical,
# 0.5 N m held); with init_noise 0.05: 20/20. At 1e5 and 1.5e5 steps it still spun the elbow
# (0 %). Two runs (the first with these values passed by --hyperparams/--env-kwargs) gave the same
# weights at 1e5 steps and the same return on the plant (9231.3).
# Tried before, trained at the plant's 2 ms (evaluated at 0 % on the plant, final state outside
# the box): gamma 0.995 / 4 gradient steps per 16 transitions / 1000-step (2 s) episodes, 1e5 steps
# (~500 env-steps/s) and gamma 0.998 / 2 per 16, 2.5e5 steps (~1000 env-steps/s): both settled on
# "shoulder up, elbow hanging" (qa = pi/2, qu = pi); 64 envs, gamma 0.998, 4 per 64, 1e6 steps
# (2370 env-steps/s, 7 min): still pumping the elbow at 1e6 (links passing near the top at 7-9 s,
# not held); the same with gSDE (use_sde, train_freq 16, 64 gradient steps): 0 % at 5e5.
pendubot_gym/PendubotSwingUp-v0:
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
    params: dfki_c1
    torque_limit: 6.0
    control_dt: 0.01
    sim_dt: 0.002
    upright_region: [0.35, 0.35, 1.0, 1.0]
    friction: none
    init_noise: [3.1416, 3.1416, 1.0, 1.0]
    max_episode_steps: 200
