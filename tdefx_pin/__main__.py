"""``python -m tdefx_pin`` is ``tdefx-sim``."""

import sys

from .cli import main

sys.exit(main())
