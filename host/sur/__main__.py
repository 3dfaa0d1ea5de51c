"""``python -m sur``: the same as the ``sur`` console script."""

import sys

from .cli import main

sys.exit(main())
