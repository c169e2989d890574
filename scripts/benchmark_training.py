"""``python scripts/benchmark_training.py ARGS`` runs ``pendubot benchmark training ARGS``
(pendubot_gym.cli.benchmark_training; --help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("benchmark", "training"))
