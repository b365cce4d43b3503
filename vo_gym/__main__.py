"""``python -m vo_gym``: the ``vo-gym`` command line."""

import sys

from vo_gym.app.cli import main

sys.exit(main())
