"""Models derived at run time: the first use of a URDF nsctrl has not seen.

The shipped robots' generated code is package data (``make derive``). For any other
URDF, :func:`ensure_generated` runs the same pipeline as ``make derive``
(:func:`nsctrl.derive.pipeline.generate_robot`: symbolic model, numeric identity checks,
CasADi C) into the cache folder of its model id, ``<cache>/models/<id>-<derive
hash>/``, once: written to a temporary folder and renamed into place under a file
lock, so concurrent first uses derive it once. Later uses find it there; the
compiled library is then built and cached by :mod:`nsctrl.build` like any other.
A progress line goes to stderr.

This module is the one place the runtime reaches the generator: the repository's
``derive/`` directory, installed as the package :mod:`nsctrl.derive` (setuptools'
``package_dir``), imported here lazily, on the first use of a new model only.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import sys
import tempfile
import time

from . import build
from .build import BuildError
from .toolchain import cancel_background


def ensure_generated(spec, *, progress: bool = True) -> tuple[str, bool]:
    """Generate the code of a robot's model if no generated code exists yet.

    Parameters
    ----------
    spec : nsctrl.spec.robot.RobotSpec
        Any robot spec (its ``model_id()``, ``kinematics()``, ``source``, ``summary``).
    progress : bool
        Print progress lines to stderr while deriving.

    Returns
    -------
    tuple of (str, bool)
        The model id, and whether it was derived now.

    Raises
    ------
    nsctrl.build.BuildError
        If the generator or SymPy is missing, the cache is not writable or an identity
        check fails.
    """
    mid = spec.model_id()
    try:
        build.model_dir(mid)
        return mid, False
    except BuildError:
        pass
    target = build.derived_dir(mid)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        lock = open(target.parent / f".{target.name}.lock", "w")
    except OSError as exc:
        raise BuildError(f"cache directory {target.parent} is not writable ({exc.strerror}); "
                         "set NSCTRL_CACHE_DIR to a writable directory") from None
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if (target / f"nsctrl_{mid}.json").exists():
            return mid, False
        try:
            from .derive.identities import IdentityError
            from .derive.pipeline import chain_for, generate_robot
        except ImportError as exc:
            raise BuildError(f"deriving the model of {spec.source} needs the generator "
                             f"nsctrl.derive and SymPy ({exc}); reinstall nsctrl with its "
                             "dependencies: pip install --force-reinstall nsctrl") from None
        t0 = time.perf_counter()
        build.precompile_shared()  # the C every model shares, on the core the derivation leaves idle

        def say(msg: str) -> None:
            if progress:
                print(f"nsctrl: {spec.source}: {msg}", file=sys.stderr, flush=True)

        say(f"new model {mid} ({spec.summary}): deriving R, S, g, U, "
            "h, J, the pose and the forward dynamics (SymPy), checking the identities, "
            "generating C (10-40 s for 7 joints on 2 cores, most of it compiling)")
        tmp = tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent)
        try:
            generate_robot(chain_for(spec.kinematics()), tmp, log=say, on_code=build.precompile_model)
            os.replace(tmp, target)
        except IdentityError as exc:
            cancel_background()
            raise BuildError(f"{spec.source}: {exc}") from None
        except BaseException:
            cancel_background()
            raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        say(f"generated in {time.perf_counter() - t0:.1f} s -> {target}")
    return mid, True
