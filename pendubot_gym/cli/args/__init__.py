"""The commands' arguments: one module per subcommand of ``pendubot``, named as its work module in
:mod:`pendubot_gym.cli`, holding its parser (``build_parser()``, the ``--help`` text) and every
check that needs no heavy layer (``parse(argv)``: the arguments parsed and checked, or a
:class:`pendubot_gym.cli.common.UsageError`).

These modules import only :mod:`pendubot_gym.cli.common` and modules that load no heavy package
(no scipy, numba, python-control, matplotlib, torch, optuna): a user's mistake is answered in one
line before the layers that do the work load. A check that builds an env (``--env-kwargs``) loads
the env when it runs, as the last check.
"""
