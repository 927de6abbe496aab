"""``python -m artprof``: the ``artprof`` command line."""

import sys

from .cli import main

sys.exit(main())
