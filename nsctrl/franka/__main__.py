"""``python -m nsctrl.franka``: see :mod:`nsctrl.franka.cli`."""

import sys

from .cli import main

sys.exit(main())
