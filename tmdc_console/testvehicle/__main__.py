"""``python -m tmdc_console.testvehicle --link URL [--mode sim|hil]``: run the PX4-style test vehicle."""

import sys

from .cli import main

sys.exit(main())
