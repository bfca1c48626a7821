"""Compile the generated C with the system C compiler and load it (cached).

One extension module per n: ``generated/nsctrl_n<n>.c`` (CasADi), its registry,
and the hand-written ``csrc/module.c``. The compiled library is a build
product: it lives in a per-user cache directory (``$NSCTRL_CACHE_DIR``, else
``$XDG_CACHE_HOME/nsctrl``, else ``~/.cache/nsctrl``) under a key that hashes
the sources, the compiler, the flags, the Python ABI and the NumPy version, so a
change to any of them rebuilds. Concurrent first runs are safe: one process
compiles under a file lock, to a temporary name renamed into place.

Each compilation appends a line to ``build.log`` in the library's cache folder.

Environment: ``CC`` (compiler, default ``cc``), ``NSCTRL_CFLAGS`` (extra flags,
e.g. ``-march=native``), ``NSCTRL_CACHE_DIR``.
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib.machinery
import importlib.resources
import importlib.util
import json
import os
import shlex
import subprocess
import sys
import sysconfig
import tempfile
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

# -fvisibility=hidden: only PyInit is exported, so the compiler may inline CasADi's helpers
BASE_CFLAGS = ("-O3", "-fPIC", "-shared", "-fvisibility=hidden", "-fno-math-errno", "-std=c99")


class BuildError(RuntimeError):
    """The generated library could not be built or loaded; the message says how to fix it."""


def generated_dir() -> Path:
    """Directory of the generated C (package data ``nsctrl.generated``)."""
    return Path(str(importlib.resources.files("nsctrl.generated")))


def csrc_dir() -> Path:
    return Path(str(importlib.resources.files("nsctrl") / "csrc"))


def cache_dir() -> Path:
    env = os.environ.get("NSCTRL_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "nsctrl"


def manifest(n: int) -> dict:
    """The manifest ``generated/nsctrl_n<n>.json`` (layouts, functions, hashes)."""
    path = generated_dir() / f"nsctrl_n{n}.json"
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise BuildError(f"no generated model for n={n}: {path} is missing; run `make derive`") from None
    except json.JSONDecodeError as exc:
        raise BuildError(f"{path} is corrupt ({exc}); run `make derive`") from None


def sources(n: int) -> list[Path]:
    g, c = generated_dir(), csrc_dir()
    return [g / f"nsctrl_n{n}.c", g / f"nsctrl_n{n}_registry.c", g / f"nsctrl_n{n}.h",
            c / "module.c", c / "nsctrl_registry.h"]


def check_generated(n: int) -> dict:
    """Verify the generated files of n against the hashes in their manifest."""
    man = manifest(n)
    for name, digest in man["files_sha256"].items():
        path = generated_dir() / name
        if not path.exists():
            raise BuildError(f"{path} is missing; run `make derive`")
        if hashlib.sha256(path.read_bytes()).hexdigest() != digest:
            raise BuildError(f"{path} does not match its manifest (edited by hand or stale); "
                             "run `make derive`")
    return man


def _compiler() -> list[str]:
    return shlex.split(os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc")[:1] or ["cc"]


def _flags() -> list[str]:
    return [*BASE_CFLAGS, *shlex.split(os.environ.get("NSCTRL_CFLAGS", ""))]


def _compiler_id(cc: list[str]) -> str:
    try:
        out = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30)
    except (FileNotFoundError, PermissionError):
        raise BuildError(f"C compiler {cc[0]!r} not found: install one (e.g. `apt-get install gcc`) "
                         "or set CC to its path") from None
    except subprocess.TimeoutExpired:
        raise BuildError(f"C compiler {cc[0]!r} did not answer `--version` within 30 s") from None
    return out.stdout.splitlines()[0] if out.stdout else cc[0]


def build_key(n: int) -> str:
    cc = _compiler()
    h = hashlib.sha256()
    for path in sources(n):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    for part in (_compiler_id(cc), *cc, *_flags(), sys.version, sysconfig.get_config_var("SOABI") or "",
                 np.__version__):
        h.update(part.encode())
    return h.hexdigest()[:20]


def _include_dirs() -> list[str]:
    py = sysconfig.get_paths()["include"]
    if not (Path(py) / "Python.h").exists():
        raise BuildError(f"Python.h not found in {py}: install the Python development headers "
                         "(e.g. `apt-get install python3-dev`)")
    return [py, np.get_include(), str(csrc_dir()), str(generated_dir())]


def compile_library(n: int, target: Path) -> None:
    """Compile the extension of n into ``target`` (written under a temporary name, then renamed)."""
    src = sources(n)
    cmd = [*_compiler(), *_flags(), *(f"-I{d}" for d in _include_dirs()),
           f"-DNSCTRL_REGISTRY=nsctrl_n{n}_registry", f"-DNSCTRL_MODINIT=PyInit__nsctrl_n{n}",
           f'-DNSCTRL_MODNAME="_nsctrl_n{n}"', str(src[3]), str(src[0]), str(src[1]), "-lm"]
    fd, tmp = tempfile.mkstemp(prefix=target.name + ".", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        res = subprocess.run([*cmd, "-o", tmp], capture_output=True, text=True)
        if res.returncode != 0:
            err = (res.stderr or res.stdout).strip().splitlines()
            first = next((ln for ln in err if "error" in ln), err[0] if err else "")
            raise BuildError(f"compiling the n={n} library failed: {first.strip() or 'no output'}; "
                             f"fix: set CC to a working C compiler (now {cmd[0]!r}) and check "
                             f"NSCTRL_CFLAGS (now {os.environ.get('NSCTRL_CFLAGS', '')!r}) "
                             f"(command: {shlex.join(cmd)})")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def library_path(n: int) -> Path:
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    return cache_dir() / f"n{n}-{build_key(n)}" / f"_nsctrl_n{n}{suffix}"


def _load(n: int, path: Path):
    name = f"_nsctrl_n{n}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _compile_logged(n: int, path: Path, note: str = "") -> None:
    """Compile into ``path`` and append a ``compiled ...`` line to ``build.log`` beside it."""
    t0 = time.perf_counter()
    compile_library(n, path)
    with open(path.parent / "build.log", "a") as log:
        log.write(f"compiled {path.name} in {time.perf_counter() - t0:.2f} s "
                  f"by pid {os.getpid()}{note}\n")


@lru_cache(maxsize=None)
def load(n: int):
    """Build if needed and import the compiled library of the n-link arm."""
    check_generated(n)
    path = library_path(n)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = open(path.parent / ".lock", "w")
    except OSError as exc:
        raise BuildError(f"cache directory {path.parent} is not writable ({exc.strerror}); "
                         "set NSCTRL_CACHE_DIR to a writable directory") from None
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            _compile_logged(n, path)
        try:
            return _load(n, path)
        except ImportError as exc:
            path.unlink(missing_ok=True)  # corrupt cache entry: rebuild once
            _compile_logged(n, path, " (rebuilt: the cached library could not be loaded)")
            try:
                return _load(n, path)
            except ImportError:
                raise BuildError(f"cannot load {path}: {exc}; delete {cache_dir()} and retry") from None


def main() -> int:
    """``python -m nsctrl.build``: compile (or find in the cache) the library of every n."""
    for n in range(2, 8):
        try:
            load(n)
        except BuildError as exc:
            print(f"nsctrl.build: {exc}", file=sys.stderr)
            return 1
        print(f"n={n}: {library_path(n)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
