"""Compile the generated C with the system C compiler and load it (cached).

One extension module per robot model, keyed by its model id (a content hash of
the kinematic structure, :mod:`nsctrl.spec.ident`): ``nsctrl_<id>.c`` (CasADi), its
registry, and the hand-written C of ``csrc/`` (module.c, loop.c, cycle.c, command.c). The generated files of the
shipped robots are package data (``generated/``); those of a URDF derived at run
time live in the cache (``models/<id>-<derive hash>/``, see :mod:`nsctrl.derived`).
The compiled library is a build product: it lives in a per-user cache directory
(``$NSCTRL_CACHE_DIR``, else ``$XDG_CACHE_HOME/nsctrl``, else ``~/.cache/nsctrl``)
under a key that hashes the sources, the compiler, the flags, the Python ABI and
the NumPy version, so a change to any of them rebuilds. Concurrent first runs are
safe: one process compiles under a file lock, to a temporary name renamed into place.
The hand-written C that is the same for every model (``SHARED_C``) is compiled once into
``shared/<hash>/`` of the cache and linked into each model's library; a new URDF's first
use compiles it in the background while it derives the model (:func:`precompile_shared`).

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
import shutil
import sys
import sysconfig
import tempfile
import threading
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from . import toolchain
from .spec import ident
from .toolchain import BASE_CFLAGS, CompileError, compiler, user_flags

# The -O level is per translation unit: the manifest's for each part of the generated C
# (derive/cparts.py: -O3 for what runs every period, -O0 for the laws' once-a-run init, -O1 for the rest), MODULE_OPT here.
MODULE_OPT = "-O2"
# The hand-written C that is the same for every model (no model's names or header: module.c
# has those) and runs every period or cycle: compiled once per compiler, flags, Python and
# NumPy into the cache (``shared/<hash>/``) and linked into every model's extension.
SHARED_C, SHARED_OPT = ("loop.c", "cycle.c", "awake.c", "command.c"), "-O3"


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


def derived_dir(model_id: str) -> Path:
    """Cache folder of the generated files of a model derived at run time."""
    return cache_dir() / "models" / f"{model_id}-{ident.source_hash()[:12]}"


def model_dir(model_id: str) -> Path:
    """The folder holding ``nsctrl_<id>.json``: package data first, then the run-time cache."""
    for d in (generated_dir(), derived_dir(model_id)):
        if (d / f"nsctrl_{model_id}.json").exists():
            return d
    raise BuildError(f"no generated model {model_id}: nsctrl_{model_id}.json is in neither "
                     f"{generated_dir()} nor {derived_dir(model_id)}; a shipped robot: "
                     f"{SHIPPED_HINT}; a URDF: nsctrl.Robot.from_urdf derives it")


SHIPPED_HINT = ("reinstall nsctrl (pip install --force-reinstall nsctrl), or run `make derive` in a "
                "source checkout")


def regenerate_hint(path: Path) -> str:
    """What to do about a missing, corrupt or stale generated file at ``path``."""
    if Path(path).resolve().is_relative_to(generated_dir().resolve()):
        return SHIPPED_HINT
    return f"delete {Path(path).parent} and use the URDF again (nsctrl.Robot.from_urdf derives it anew)"


def shipped_models() -> list[str]:
    """Model ids of the generated code shipped as package data."""
    return sorted(p.stem.removeprefix("nsctrl_") for p in generated_dir().glob("nsctrl_*.json"))


def planar_id(n: int) -> str:
    """Model id of the planar n-link arm."""
    return ident.model_id(ident.planar_structure(n))


def manifest(model_id: str, where: Path | None = None) -> dict:
    """The manifest ``nsctrl_<id>.json`` (layouts, functions, hashes): the one owner of the
    interface with the generated C; in ``where`` if given, else in :func:`model_dir`."""
    path = (where or model_dir(model_id)) / f"nsctrl_{model_id}.json"
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise BuildError(f"{path} is corrupt ({exc}); {regenerate_hint(path)}") from None


def sources(model_id: str, where: Path | None = None) -> list[Path]:
    g, c = where or model_dir(model_id), csrc_dir()
    prefix = f"nsctrl_{model_id}"
    return [g / f"{prefix}.c", g / f"{prefix}_registry.c", g / f"{prefix}.h",
            c / "module.c", c / "nsctrl_registry.h", c / "loop.c", c / "nsctrl_module.h",
            c / "cycle.c", c / "nsctrl_call.h", c / "awake.c", c / "command.c"]


def check_generated(model_id: str) -> dict:
    """Verify the generated files of a model against the hashes in its manifest."""
    man = manifest(model_id)
    d = model_dir(model_id)
    for name, digest in man["files_sha256"].items():
        path = d / name
        if not path.exists():
            raise BuildError(f"{path} is missing; {regenerate_hint(path)}")
        if hashlib.sha256(path.read_bytes()).hexdigest() != digest:
            raise BuildError(f"{path} does not match its manifest (edited by hand or stale); "
                             f"{regenerate_hint(path)}")
    return man


def _flags() -> list[str]:
    return [*BASE_CFLAGS, *user_flags()]


def _compiler_id(cc: list[str]) -> str:
    try:
        return toolchain.compiler_id(cc)
    except CompileError as exc:
        raise BuildError(str(exc)) from None


def build_key(model_id: str, where: Path | None = None) -> str:
    cc = compiler()
    h = hashlib.sha256()
    for path in sources(model_id, where):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    h.update(json.dumps(parts(model_id, where), sort_keys=True).encode())
    for part in (_compiler_id(cc), *cc, *_flags(), MODULE_OPT, sys.version, sysconfig.get_config_var("SOABI") or "",
                 np.__version__):
        h.update(part.encode())
    return h.hexdigest()[:20]


def _csrc_includes() -> list[str]:
    py = sysconfig.get_paths()["include"]
    if not (Path(py) / "Python.h").exists():
        raise BuildError(f"Python.h not found in {py}: install the Python development headers "
                         "(e.g. `apt-get install python3-dev`)")
    return [py, np.get_include(), str(csrc_dir())]


def include_dirs(model_id: str, where: Path | None = None) -> list[str]:
    """Include folders of a model's extension: Python, NumPy, csrc/ and the generated C."""
    return [*_csrc_includes(), str(where or model_dir(model_id))]


def shared_jobs() -> list[tuple[list[str], Path]]:
    """The compiler commands of :data:`SHARED_C`, (command, object in the cache): the
    object's folder is named by a hash of csrc/, the compiler, the flags, Python and NumPy."""
    cc, user = compiler(), user_flags()
    base = [*cc, *BASE_CFLAGS, *(f"-I{d}" for d in _csrc_includes()), SHARED_OPT, *user]
    h = hashlib.sha256()
    for path in sorted(csrc_dir().glob("*.[ch]")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    for part in (_compiler_id(cc), *base, sys.version, sysconfig.get_config_var("SOABI") or "", np.__version__):
        h.update(part.encode())
    d = cache_dir() / "shared" / h.hexdigest()[:20]
    return [([*base, "-c", str(csrc_dir() / name)], d / f"{Path(name).stem}.o") for name in SHARED_C]


def _missing_shared(jobs: list[tuple[list[str], Path]], objdir: Path) -> list[list[str]]:
    """The commands compiling the objects of ``jobs`` (:func:`shared_jobs`) not yet in the
    cache, each into ``objdir``; :func:`_install_shared` then moves them into place."""
    return [[*cmd, "-o", str(objdir / f"shared-{obj.name}")] for cmd, obj in jobs if not obj.exists()]


def _install_shared(jobs: list[tuple[list[str], Path]], objdir: Path) -> None:
    """Rename the objects compiled by :func:`_missing_shared` into the cache (concurrent
    builds may both compile one: the same object, renamed atomically)."""
    for _, obj in jobs:
        if (objdir / f"shared-{obj.name}").exists():
            obj.parent.mkdir(parents=True, exist_ok=True)
            os.replace(objdir / f"shared-{obj.name}", obj)


_precompiling: list[threading.Thread] = []


def precompile_shared() -> None:
    """Start compiling the missing objects of :data:`SHARED_C` in the background, one at a
    time: a new model's first use calls this before deriving the model, so that they
    compile on the core the derivation leaves idle; :func:`compile_library` waits for them."""
    jobs = shared_jobs()
    if _precompiling or all(obj.exists() for _, obj in jobs):
        return
    cache_dir().mkdir(parents=True, exist_ok=True)
    objdir = Path(tempfile.mkdtemp(prefix="shared.", suffix=".objs", dir=cache_dir()))

    def work():
        try:
            _run(_missing_shared(jobs, objdir), "shared", width=1)
            _install_shared(jobs, objdir)
        except (BuildError, OSError):
            pass  # compile_library compiles them again and reports the error
        finally:
            shutil.rmtree(objdir, ignore_errors=True)

    _precompiling.append(threading.Thread(target=work, name="nsctrl-precompile", daemon=True))
    _precompiling[-1].start()


def parts(model_id: str, where: Path | None = None) -> list[dict]:
    """The translation units of a model's generated C (manifest ``"parts"``, see
    :mod:`derive.cparts`): each ``{"opt", "functions", "lines"}``."""
    man = manifest(model_id, where)
    return man.get("parts") or [{"opt": "-O3", "functions": sorted(man["functions"]), "lines": 1}]


def compile_jobs(model_id: str, objdir: Path, where: Path | None = None) -> list[tuple[list[str], Path]]:
    """The compiler commands of a model's extension, (command, object), costliest first:
    each part of the generated C at its own -O level (``-DNSCTRL_PART=k``, its CasADi
    helpers prefixed per part), then the registry and the hand-written C of ``csrc/``
    (the generated files in ``where`` if given, else in :func:`model_dir`)."""
    src, p = sources(model_id, where), f"nsctrl_{model_id}"
    base = [*compiler(), *BASE_CFLAGS, *(f"-I{d}" for d in include_dirs(model_id, where))]
    user = user_flags()
    units = parts(model_id, where)
    weight = {"-O3": 1.8, "-O2": 1.6, "-O0": 0.6}  # compile time per line against -O1's (derive/cparts.py)
    order = sorted(range(len(units)), key=lambda k: -units[k]["lines"] * weight.get(units[k]["opt"], 1))
    jobs = []
    for k in order:
        defs = ([f"-DNSCTRL_PART={k}", "-DCASADI_CODEGEN_PREFIX", f"-DCODEGEN_PREFIX={p}_part{k}_"]
                if len(units) > 1 else [])
        jobs.append(([*base, units[k]["opt"], *user, *defs, "-c", str(src[0])], objdir / f"part{k}.o"))
    mod = [f"-DNSCTRL_REGISTRY={p}_registry", f"-DNSCTRL_MODINIT=PyInit__{p}", f'-DNSCTRL_MODNAME="_{p}"']
    # every hand-written .c of csrc/ and the registry; those that run every period or cycle at -O3
    hot = {"loop.c", "cycle.c", "command.c"}
    for s in src[1:]:
        if s.suffix == ".c":
            opt = "-O3" if s.name in hot else MODULE_OPT
            jobs.append(([*base, opt, *user, *mod, "-c", str(s)], objdir / f"{s.stem}.o"))
    return jobs


def precompile_model(model_id: str, where: Path) -> None:
    """Start compiling a model's translation units (not :data:`SHARED_C`) from its generated
    files in ``where`` (a folder not yet in place: a new URDF's C, while its identities are
    checked) in the background (:func:`nsctrl.toolchain.start_background`, under the build
    key of those files); :func:`compile_library` of the same key takes the objects,
    :func:`nsctrl.toolchain.cancel_background` drops them."""
    cache_dir().mkdir(parents=True, exist_ok=True)
    objdir = Path(tempfile.mkdtemp(prefix=f"{model_id}.", suffix=".pre", dir=cache_dir()))
    src = objdir / "src"  # a copy: ``where`` is renamed into place while the compilers run
    src.mkdir()
    for path in Path(where).glob(f"nsctrl_{model_id}*"):
        shutil.copyfile(path, src / path.name)
    jobs = [(cmd, obj) for cmd, obj in compile_jobs(model_id, objdir, src) if Path(cmd[-1]).name not in SHARED_C]
    toolchain.start_background(build_key(model_id, src), jobs, objdir, model_id)


def _run(cmds: list[list[str]], what: str, width: int | None = None, stop=None) -> None:
    """:func:`nsctrl.toolchain.run`, its failure a :class:`BuildError`."""
    try:
        toolchain.run(cmds, what, width, stop)
    except CompileError as exc:
        raise BuildError(str(exc)) from None


def compile_library(model_id: str, target: Path) -> int:
    """Compile the extension of a model into ``target``: its translation units in parallel
    (:func:`compile_jobs`; those of :data:`SHARED_C` from the cache, compiled in the same
    batch if missing), linked to a temporary name, then renamed. Returns how many objects
    :func:`precompile_model` had compiled already."""
    objdir = Path(tempfile.mkdtemp(prefix=target.name + ".", suffix=".objs", dir=target.parent))
    tmp = objdir / target.name
    try:
        for thread in _precompiling:
            thread.join()
        _precompiling.clear()
        shared = shared_jobs()
        jobs = [(cmd, obj) for cmd, obj in compile_jobs(model_id, objdir) if Path(cmd[-1]).name not in SHARED_C]
        done = toolchain.take_background(build_key(model_id), objdir)
        _run([[*cmd, "-o", str(obj)] for cmd, obj in jobs if obj.name not in done]
             + _missing_shared(shared, objdir), model_id)
        _install_shared(shared, objdir)
        _run([[*compiler(), "-shared", *user_flags(),
               *(str(obj) for _, obj in jobs + shared), "-lm", "-o", str(tmp)]], model_id)
        os.replace(tmp, target)
        return len(done)
    finally:
        shutil.rmtree(objdir, ignore_errors=True)


def library_path(model_id: str) -> Path:
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    return cache_dir() / f"{model_id}-{build_key(model_id)}" / f"_nsctrl_{model_id}{suffix}"


def _load(model_id: str, path: Path):
    name = f"_nsctrl_{model_id}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _compile_logged(model_id: str, path: Path, note: str = "") -> None:
    """Compile into ``path`` and append a ``compiled ...`` line to ``build.log`` beside it."""
    t0 = time.perf_counter()
    early = compile_library(model_id, path)
    note += f" ({early} objects compiled while the model was checked)" if early else ""
    with open(path.parent / "build.log", "a") as log:
        log.write(f"compiled {path.name} in {time.perf_counter() - t0:.2f} s "
                  f"by pid {os.getpid()}{note}\n")


@lru_cache(maxsize=None)
def load(model_id: str):
    """Build if needed and import the compiled library of a model."""
    check_generated(model_id)
    path = library_path(model_id)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = open(path.parent / ".lock", "w")
    except OSError as exc:
        raise BuildError(f"cache directory {path.parent} is not writable ({exc.strerror}); "
                         "set NSCTRL_CACHE_DIR to a writable directory") from None
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            _compile_logged(model_id, path)
        try:
            return _load(model_id, path)
        except ImportError as exc:
            path.unlink(missing_ok=True)  # corrupt cache entry: rebuild once
            _compile_logged(model_id, path, " (rebuilt: the cached library could not be loaded)")
            try:
                return _load(model_id, path)
            except ImportError:
                raise BuildError(f"cannot load {path}: {exc}; delete {cache_dir()} and retry") from None


def main() -> int:
    """``python -m nsctrl.build``: compile (or find in the cache) the library of every shipped model."""
    for mid in shipped_models():
        try:
            load(mid)
        except BuildError as exc:
            print(f"nsctrl.build: {exc}", file=sys.stderr)
            return 1
        print(f"{mid}: {library_path(mid)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
