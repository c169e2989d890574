"""Sweeps of seeds x algorithms x training randomisation x env ids on Optuna studies
(scripts/sweep.py, console script pendubot-sweep).

Modules: :mod:`~pendubot_gym.training.sweep.grid` (the grid file and its cells),
:mod:`~pendubot_gym.training.sweep.evalset` (the fixed evaluation set's fields, checked as the grid is read),
:mod:`~pendubot_gym.training.sweep.evaluation` (the evaluation set run through the comparison protocol),
:mod:`~pendubot_gym.training.sweep.storage` (an Optuna storage from a URL, heartbeat and retry),
:mod:`~pendubot_gym.training.sweep.worker` (enqueue the cells, pull them until the grid is done),
:mod:`~pendubot_gym.reporting.stats` (mean, IQM, bootstrap and Wilson intervals),
:mod:`~pendubot_gym.reporting.sweep` (report.md, CSV and plots), :mod:`~pendubot_gym.cli.sweep`.
"""
