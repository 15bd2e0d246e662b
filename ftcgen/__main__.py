import sys

from ftcgen.entry import main  # catches SIGINT and SIGTERM before the command line is imported

sys.exit(main())
