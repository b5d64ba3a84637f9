"""`python -m pipelines.takeovers`: see collection.py."""

import sys

from pipelines.takeovers.collection import main

sys.exit(main())
