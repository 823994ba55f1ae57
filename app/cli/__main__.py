"""``python -m app.cli``: the ``spectracad`` command line."""

import sys

from app.cli import main

sys.exit(main())
