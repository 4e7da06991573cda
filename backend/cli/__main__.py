"""`python -m backend.cli …`: the `anycost` command without its console script."""

import sys

from backend.cli import main

sys.exit(main())
