"""``python -m demcal`` runs the command line, like the ``demcal`` entry point."""

import sys

from demcal.cli import main

sys.exit(main())
