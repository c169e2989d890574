# A tiny grid for the tests and a first try (8 cells of 256 env steps; about 10 s a cell here):
#   python scripts/sweep.py run configs/sweep/tiny.yml --out /tmp/sweep_tiny
study: tiny
algos: [ppo]
envs: [pendubot_gym/PendubotSwingUp-v0, pendubot_gym/PendubotSwingUpRandomized-v0]
seeds: [0, 1]
configs: {ppo: ppo}                 # the shipped RL Zoo file (pendubot train --config ppo)
train:
  nominal: {}
  shoulder_0.5-2: {randomize: {friction: {actuated: [0.5, 2.0]}, distribution: log-uniform}}
total_steps: 256
hyperparams: {n_envs: 2, n_steps: 64, batch_size: 64, n_epochs: 1}
train_args: [--eval-env-kwargs, "{}", --eval-freq, "0", --final-eval-episodes, "0", --checkpoint-freq, "0",
             --vec-env, dummy]
evaluation:
  plant: eom2015
  seed: 0
  episodes: 2
  randomized_episodes: 0
  friction_levels: [0.0, 1.0, 2.0]
  runs_per_level: 2
