"""``python -m nsctrl.study``: see :mod:`nsctrl.study.cli`."""

import sys

try:  # Ctrl-C while the modules load is an interrupt too, not a traceback
    from .cli import main
except KeyboardInterrupt:
    print("python -m nsctrl.study: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

sys.exit(main())
