"""``python -m wfbridge``: the command line (:mod:`wfbridge.cli`)."""

import sys

from .cli import main

sys.exit(main())
