"""``python -m ftcgen.cli``: the console script ``ftcgen``."""

import sys

from ftcgen.cli import main

sys.exit(main())
