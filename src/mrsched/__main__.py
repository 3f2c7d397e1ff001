"""``python -m mrsched`` runs the CLI."""

import sys

from mrsched.cli import main

sys.exit(main())
