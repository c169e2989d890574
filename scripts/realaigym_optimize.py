"""``python scripts/realaigym_optimize.py ARGS`` runs ``pendubot realaigym-optimize ARGS``
(pendubot_gym.cli.realaigym_optimize; --help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("realaigym-optimize"))
