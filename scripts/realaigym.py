"""``python scripts/realaigym.py ARGS`` runs ``pendubot realaigym ARGS`` (pendubot_gym.cli.realaigym; --help
lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("realaigym"))
