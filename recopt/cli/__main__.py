"""``python -m recopt.cli``: the ``recopt`` command."""

import sys

from .entry_point import main

sys.exit(main())
