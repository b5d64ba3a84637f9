import sys

from tools.launcher.cli import main

sys.exit(main())
