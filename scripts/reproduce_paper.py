"""``python scripts/reproduce_paper.py ARGS`` runs ``pendubot reproduce-paper ARGS``
(pendubot_gym.cli.reproduce_paper; --help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("reproduce-paper"))
