"""``python -m ddarm_sim.cli``: the ``ddarm`` command."""

import sys

from ddarm_sim.cli import main

sys.exit(main())
