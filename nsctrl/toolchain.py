"""The system C compiler: its command, flags and identity, and running many compiles at once.

Environment: ``CC`` (compiler, default the one Python was built with, else ``cc``),
``NSCTRL_CFLAGS`` (extra flags, e.g. ``-march=native``). :mod:`nsctrl.build` compiles
the generated C with it.
"""

from __future__ import annotations

import atexit
import os
import shlex
import shutil
import subprocess
import sysconfig
import tempfile
import threading
import time
from pathlib import Path

# -fvisibility=hidden: only PyInit is exported, so the compiler may inline CasADi's helpers.
# -Werror=implicit-function-declaration: a part of the generated C calling a function that is
# not in it fails to compile, naming the function (not to load, as an undefined symbol).
# The -O level is per translation unit (nsctrl.build).
BASE_CFLAGS = ("-fPIC", "-fvisibility=hidden", "-fno-math-errno", "-std=c99",
               "-Werror=implicit-function-declaration")


class CompileError(RuntimeError):
    """A compiler could not be started or failed; the message says how to fix it."""


class Cancelled(Exception):
    """:func:`run` was stopped by its ``stop`` event before every command finished."""


def compiler() -> list[str]:
    """The C compiler command: ``$CC``, else the one Python was built with, else ``cc``."""
    return shlex.split(os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc")[:1] or ["cc"]


def user_flags() -> list[str]:
    """The extra flags of ``$NSCTRL_CFLAGS``."""
    return shlex.split(os.environ.get("NSCTRL_CFLAGS", ""))


def compiler_id(cc: list[str]) -> str:
    """The first line of ``cc --version`` (part of every cache key)."""
    try:
        out = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30)
    except (FileNotFoundError, PermissionError):
        raise CompileError(f"C compiler {cc[0]!r} not found: install one (e.g. `apt-get install gcc`) "
                           "or set CC to its path") from None
    except subprocess.TimeoutExpired:
        raise CompileError(f"C compiler {cc[0]!r} did not answer `--version` within 30 s") from None
    return out.stdout.splitlines()[0] if out.stdout else cc[0]


def cores() -> int:
    """The cores this process may use."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def run(cmds: list[list[str]], what: str, width: int | None = None,
        stop: threading.Event | None = None, widen: threading.Event | None = None) -> None:
    """Run compiler commands, ``width`` (default :func:`cores`) at once (all cores once
    ``widen`` is set), the next one started as soon as any finishes; raise
    :class:`CompileError` with the first error line of the first that fails, or
    :class:`Cancelled` (the running ones killed) once ``stop`` is set."""
    todo, running, failed = list(cmds), [], None
    while (todo and failed is None) or running:
        if stop is not None and stop.is_set():
            for _, out, proc in running:
                proc.kill()
                proc.wait()
                out.close()
            raise Cancelled(what)
        while todo and failed is None and len(running) < (
                cores() if width is None or (widen is not None and widen.is_set()) else width):
            cmd, out = todo.pop(0), tempfile.TemporaryFile("w+")  # a file: no pipe to fill up
            running.append((cmd, out, subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, text=True)))
        done = [r for r in running if r[2].poll() is not None]
        if not done:
            time.sleep(0.005)
            continue
        for cmd, out, proc in done:
            running.remove((cmd, out, proc))
            out.seek(0)
            if proc.returncode != 0 and failed is None:
                failed = (cmd, out.read())
            out.close()
    if failed:
        cmd, out = failed
        err = out.strip().splitlines()
        first = next((ln for ln in err if "error" in ln), err[0] if err else "")
        raise CompileError(f"compiling the {what} library failed: {first.strip() or 'no output'}; "
                           f"fix: set CC to a working C compiler (now {cmd[0]!r}) and check "
                           f"NSCTRL_CFLAGS (now {os.environ.get('NSCTRL_CFLAGS', '')!r}) "
                           f"(command: {shlex.join(cmd)})")


_background: dict[str, tuple[threading.Thread, threading.Event, Path, threading.Event]] = {}


def start_background(key: str, jobs: list[tuple[list[str], Path]], objdir: Path, what: str) -> None:
    """Run the compiler commands of ``jobs`` ((command, object in ``objdir``), :func:`run`)
    in a background thread, under ``key``, on all cores but one (the caller's work goes
    on meanwhile); :func:`take_background` of the same key widens them to every core,
    waits for them and takes the objects. A failed command leaves no objects (the caller
    compiles them again and reports the error)."""
    if key in _background:
        shutil.rmtree(objdir, ignore_errors=True)
        return
    stop, widen = threading.Event(), threading.Event()

    def work():
        try:
            run([[*cmd, "-o", str(obj)] for cmd, obj in jobs], what, max(1, cores() - 1), stop, widen)
        except (CompileError, Cancelled, OSError):
            for _, obj in jobs:
                obj.unlink(missing_ok=True)

    _background[key] = (threading.Thread(target=work, name=f"nsctrl-compile-{what}", daemon=True), stop, objdir,
                        widen)
    _background[key][0].start()


def take_background(key: str, objdir: Path) -> set[str]:
    """Wait for the :func:`start_background` of ``key`` (if any) and move its objects into
    ``objdir``; their file names."""
    if key not in _background:
        return set()
    thread, _, pre, widen = _background.pop(key)
    widen.set()
    thread.join()
    names = {obj.name for obj in pre.glob("*.o")}
    for name in names:
        os.replace(pre / name, objdir / name)
    shutil.rmtree(pre, ignore_errors=True)
    return names


def cancel_background() -> None:
    """Stop every :func:`start_background` and drop its objects (e.g. its model failed its checks)."""
    while _background:
        thread, stop, pre, _ = _background.popitem()[1]
        stop.set()
        thread.join()
        shutil.rmtree(pre, ignore_errors=True)


atexit.register(cancel_background)  # a process that never took its objects leaves none behind


__all__ = ["cancel_background", "start_background", "take_background", "BASE_CFLAGS", "Cancelled", "CompileError", "compiler", "compiler_id", "cores", "run",
           "user_flags"]
