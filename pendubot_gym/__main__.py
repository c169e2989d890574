"""``python -m pendubot_gym ARGS`` is the ``pendubot ARGS`` command (:mod:`pendubot_gym.cli.main`)."""

import sys

from pendubot_gym.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
