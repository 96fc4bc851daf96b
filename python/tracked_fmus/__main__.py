"""`python -m tracked_fmus`: the console command `tracked-fmus`."""

import sys

from tracked_fmus.cli import main

sys.exit(main())
