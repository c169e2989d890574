# The PPO swing-up sweep (reports/sweep_ppo_swingup): 5 seeds of the shipped swing-up's recipe
# (the shipped ppo config's PendubotSwingUp-v0 entry, 1.5M steps, random starts over the whole circle,
# evaluated on the plain task), trained on the nominal shoulder friction and with every shoulder
# coefficient scaled log-uniformly in [0.5, 2] per episode (the Randomized ids' draw). Run with
# two workers (two shells, the same command):
#   python scripts/sweep.py run configs/sweep/ppo_swingup.yml
#   python scripts/sweep.py report configs/sweep/ppo_swingup.yml --report-out results/sweep_ppo_swingup
study: ppo_swingup
algos: [ppo]
envs: [pendubot_gym/PendubotSwingUp-v0]
seeds: [0, 1, 2, 3, 4]
configs: {ppo: ppo}                 # the shipped RL Zoo file (pendubot train --config ppo)
train:
  nominal: {}
  shoulder_0.5-2: {randomize: {friction: {actuated: [0.5, 2.0]}, distribution: log-uniform}}
total_steps: null  # the config's n_timesteps (1.5M)
train_args: [--eval-env-kwargs, "{}", --eval-freq, "0", --final-eval-episodes, "0", --checkpoint-freq, "0",
             --vec-env, adapter]
evaluation:
  plant: eom2015
  seed: 0
  episodes: 100
  randomized_episodes: 100
  friction_levels: [0.0, 1.0, 2.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0]  # the shipped PPO: 100 % to 6, 0 % from 8
  runs_per_level: 20
