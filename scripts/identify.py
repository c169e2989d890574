"""``python scripts/identify.py ARGS`` runs ``pendubot identify ARGS`` (pendubot_gym.cli.identify; --help lists
the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("identify"))
