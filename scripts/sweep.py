"""``python scripts/sweep.py ARGS`` runs ``pendubot sweep ARGS`` (pendubot_gym.cli.sweep; --help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("sweep"))
