"""``python scripts/run_rig.py ARGS`` runs ``pendubot run-rig ARGS`` (pendubot_gym.cli.run_rig; --help lists
the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("run-rig"))
