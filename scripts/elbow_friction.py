"""``python scripts/elbow_friction.py ARGS`` runs ``pendubot elbow-friction ARGS``
(pendubot_gym.cli.elbow_friction; --help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("elbow-friction"))
