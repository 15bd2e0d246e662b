import sys

from ftcgen.cli import main

sys.exit(main())
