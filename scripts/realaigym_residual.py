"""``python scripts/realaigym_residual.py ARGS`` runs ``pendubot realaigym-residual ARGS``
(pendubot_gym.cli.realaigym_residual; --help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("realaigym-residual"))
