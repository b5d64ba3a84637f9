import sys

from shared.launcher.cli import main

sys.exit(main())
