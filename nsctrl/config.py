"""Compatibility: the names nsctrl.config had before the files' readers became the package
:mod:`nsctrl.spec` (issue 18). New code imports from :mod:`nsctrl.spec`; nothing in nsctrl
imports this module."""

from .spec import *  # noqa: F401,F403
from .spec import __all__  # noqa: F401
