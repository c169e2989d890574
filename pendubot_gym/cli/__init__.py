"""The command lines: one ``pendubot`` command (:mod:`~pendubot_gym.cli.main`) with one module per
subcommand (argument parsing, the checks before any work, printing), and the shared argument
helpers and options (:mod:`~pendubot_gym.cli.common`)."""
