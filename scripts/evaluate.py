"""``python scripts/evaluate.py ARGS`` runs ``pendubot evaluate ARGS`` (pendubot_gym.cli.evaluate; --help lists
the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("evaluate"))
