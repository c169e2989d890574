"""``python scripts/train.py ARGS`` runs ``pendubot train ARGS`` (pendubot_gym.cli.train; --help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("train"))
