type: residual
base: models/realaigym_trajopt_tvlqr
scale: 1.5
hold: 5
smooth: 0.02
n_traj: 1100
residual: residual.zip
description: PPO residual (at most scale N m, held for hold steps of 2 ms) on the
  base controller, trained on the robustness benchmark's imperfections
