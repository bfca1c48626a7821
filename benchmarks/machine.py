"""The machine probe: CPU, compiler, versions, how busy the cores are, peak memory."""

from __future__ import annotations

import os
import platform
import resource
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import HERE
from benchmarks.harness import HARNESS_CFLAGS, cc_command


def _version(module: str) -> str | None:
    try:
        from importlib.metadata import version

        return version(module)
    except Exception:
        return None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_busy(seconds: float = 0.5) -> float | None:
    """Fraction of all cores busy (not idle) over ``seconds`` while this process sleeps:
    what other processes take from the benchmark (Linux /proc/stat; None elsewhere)."""
    def sample():
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
        idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
        return sum(fields[:8]), idle

    try:
        t0, i0 = sample()
        time.sleep(seconds)
        t1, i1 = sample()
    except (OSError, ValueError, IndexError):
        return None
    return 1.0 - (i1 - i0) / max(t1 - t0, 1)


def machine_info() -> dict:
    cc = cc_command()
    try:
        cc_version = subprocess.run([*cc, "--version"], capture_output=True, text=True,
                                    timeout=30).stdout.splitlines()[0]
    except Exception:
        cc_version = None
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=HERE.parent, timeout=10).stdout.strip() or None
    except Exception:
        commit = None
    from nsctrl import build

    return {
        "cpu": _cpu_model(), "cores": os.cpu_count(), "machine": platform.machine(),
        "platform": platform.platform(), "python": platform.python_version(),
        "numpy": np.__version__, "casadi": _version("casadi"), "pin": _version("pin"),
        "mujoco": _version("mujoco"), "cc": cc_version,
        "harness_cflags": [*HARNESS_CFLAGS, *shlex.split(os.environ.get("NSCTRL_CFLAGS", ""))],
        "extension_cflags": [*build.BASE_CFLAGS, *shlex.split(os.environ.get("NSCTRL_CFLAGS", ""))],
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "OPENBLAS_L2_SIZE": os.environ.get("OPENBLAS_L2_SIZE"),
        "git_commit": commit,
        "loadavg_at_start": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "cpu_busy_at_start": cpu_busy(),
        "derive_sha256": build.manifest(build.planar_id(4))["derive_sha256"],
    }


# ---------------------------------------------------------------------------------------
# scenarios


def peak_rss() -> tuple[int, str]:
    """This process's peak resident set size in bytes, and where it was read.

    Linux: VmHWM of /proc/self/status, the high-water mark of this process's own memory.
    Not ru_maxrss: on Linux that is carried over from the parent across fork and exec (it
    starts at the forking process's RSS, here the suite's, hundreds of MiB), so a child's
    ru_maxrss cannot show a growth smaller than that. Elsewhere ru_maxrss (KiB on Linux,
    bytes on macOS)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024, "VmHWM"
    except OSError:
        pass
    scale = 1 if sys.platform == "darwin" else 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale, "ru_maxrss"
