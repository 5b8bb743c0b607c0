"""``python -m firmopt.cli ...``: the ``firmopt`` command."""

import sys

from . import main

sys.exit(main())
