"""``python -m uav_tracker`` runs the CLI."""

import sys

from uav_tracker.cli import main

sys.exit(main())
