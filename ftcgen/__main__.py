import sys

from ftcgen.entry import main  # catches SIGINT, SIGTERM and SIGHUP before the command line is imported

sys.exit(main())
