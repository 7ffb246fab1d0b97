"""``python -m tidem``: the tidem command line."""
import sys

from .cli import main

sys.exit(main())
