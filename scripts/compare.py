"""``python scripts/compare.py ARGS`` runs ``pendubot compare ARGS`` (pendubot_gym.cli.compare; --help lists
the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("compare"))
