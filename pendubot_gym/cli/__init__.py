"""The command lines: one ``pendubot`` command (:mod:`~pendubot_gym.cli.main`); for each subcommand
an arguments module (:mod:`~pendubot_gym.cli.args`: its parser and the checks before any heavy
module loads) and a work module here (the layers it runs, the checks that need them, the work and
its printing); the shared argument helpers and options (:mod:`~pendubot_gym.cli.common`)."""
