"""``python scripts/rollout.py ARGS`` runs ``pendubot rollout ARGS`` (pendubot_gym.cli.rollout; --help lists
the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("rollout"))
