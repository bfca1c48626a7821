"""franka-sim, the FCI protocol simulator, as a local test robot (docs/franka.md).

franka-sim (PyPI, Apache-2.0) serves the FCI wire protocol on a MuJoCo plant, so that
libfranka (and ``python -m nsctrl.franka``) talks to it as to an arm. It pins NumPy and
MuJoCo versions of its own, so it lives in its own virtual environment, created once and
cached (``$NSCTRL_CACHE_DIR``, else ``~/.cache/nsctrl``, folder ``franka-sim-<hash>``).

* :func:`ensure_env` creates that environment (pip from PyPI) under a file lock.
* :func:`write_mjcf` writes the MJCF the server loads, offline: MuJoCo's URDF import of
  the shipped FR3 (``nsctrl/robots/fr3.urdf``) with the joint armature, damping and
  Coulomb friction of a scenario's ``[plant]`` (without them the bare arm is unstable at
  zero torque).
* :class:`FrankaSim` starts the server bound to one loopback address on port 1337 (the
  port libfranka always uses), with the comm-constraint and motion-limit rules enforced,
  and stops it.

``python -m nsctrl.franka.simserver [--host 127.0.0.1]`` runs one until Ctrl-C.
"""

from __future__ import annotations

import argparse
import fcntl
import hashlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REQUIREMENT = "franka-sim==1.1.7"
PORT = 1337  # libfranka's FCI command port (not configurable in libfranka)

_SERVER = r"""
import logging, os, signal, sys
logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
host, mjcf = sys.argv[1], sys.argv[2]
if len(sys.argv) > 3:  # the cores it may use, set before any thread starts (all inherit it)
    os.sched_setaffinity(0, {int(c) for c in sys.argv[3].split(",")})
os.environ["FR3_MJCF"] = mjcf
from franka_sim import FrankaSimServer
server = FrankaSimServer(host=host, enable_gripper=False, enforce_comm_constraints=True,
                         enforce_motion_limits=True)
def stop(*_):
    server.stop()
    os._exit(0)
signal.signal(signal.SIGTERM, stop)
signal.signal(signal.SIGINT, stop)
try:  # the physics loop paced at 1 kHz: real-time priority where permitted (best effort)
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
except (AttributeError, PermissionError, OSError):
    pass
print("nsctrl-franka-sim: starting", flush=True)
server.start()
"""

_MJCF = r"""
import sys, xml.etree.ElementTree as ET
import mujoco
import numpy as np
urdf, out = sys.argv[1], sys.argv[2]
armature, damping, friction = (list(map(float, a.split(","))) for a in sys.argv[3:6])
text = open(urdf).read()
# MuJoCo's URDF import: keep the inertias as given (no geoms to infer them from)
text = text.replace("<robot name=\"fr3\">", "<robot name=\"fr3\"><mujoco><compiler "
                    "discardvisual=\"true\" balanceinertia=\"false\" inertiafromgeom=\"false\"/>"
                    "</mujoco>", 1)
model = mujoco.MjModel.from_xml_string(text)
tmp = out + ".raw.xml"
mujoco.mj_saveLastXML(tmp, model)
tree = ET.parse(tmp)
joints = {j.get("name"): j for j in tree.iter("joint")}
for i in range(7):
    j = joints[f"joint{i + 1}"]
    j.set("armature", repr(armature[i]))
    j.set("damping", repr(damping[i]))
    j.set("frictionloss", repr(friction[i]))
# the flange (link8, fixed on link7, fused into it by the import) as link7's body frame, so
# that franka-sim's O_T_EE (link7's frame) is the flange, as on the arm: shift the body along
# its joint axis z by the flange offset, the joint and the inertia back by it
flange = ET.parse(urdf).getroot().find("joint[@name='joint8']/origin")
assert flange.get("rpy", "0 0 0").split() == ["0", "0", "0"], "flange rotated: not handled"
dz = float(flange.get("xyz").split()[2])
body = next(b for b in tree.iter("body") if b.get("name") == "link7")
quat = np.array([float(v) for v in body.get("quat", "1 0 0 0").split()])
zaxis = np.zeros(3)
mujoco.mju_rotVecQuat(zaxis, np.array([0.0, 0.0, 1.0]), quat)
pos = [float(v) for v in body.get("pos", "0 0 0").split()]
body.set("pos", " ".join(repr(p + dz * z) for p, z in zip(pos, zaxis)))
joints["joint7"].set("pos", f"0 0 {-dz!r}")
inertial = body.find("inertial")
ipos = [float(v) for v in inertial.get("pos").split()]
inertial.set("pos", f"{ipos[0]!r} {ipos[1]!r} {ipos[2] - dz!r}")
tree.write(out)
mujoco.MjModel.from_xml_path(out)  # it loads
"""


def cache_root() -> Path:
    env = os.environ.get("NSCTRL_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "nsctrl"


def env_dir() -> Path:
    """The cached environment of franka-sim: keyed by the requirement and this Python."""
    key = f"{REQUIREMENT} {sys.version_info[:2]}".encode()
    return cache_root() / f"franka-sim-{hashlib.sha256(key).hexdigest()[:12]}"


def env_python(env: Path | None = None) -> Path:
    return (env or env_dir()) / "bin" / "python"


def ensure_env(log=sys.stderr) -> Path:
    """The Python of franka-sim's own environment, created (pip install) on first use.

    Raises RuntimeError naming the pip log when the install fails.
    """
    env = env_dir()
    ok = env / ".installed"
    if ok.exists():
        return env_python(env)
    env.parent.mkdir(parents=True, exist_ok=True)
    with open(env.parent / f".{env.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if ok.exists():
            return env_python(env)
        print(f"nsctrl: creating franka-sim's environment {env} (pip install {REQUIREMENT}, "
              "once)", file=log, flush=True)
        subprocess.run([sys.executable, "-m", "venv", "--clear", str(env)], check=True)
        pip_log = env / "pip.log"
        with open(pip_log, "w") as f:
            r = subprocess.run([str(env_python(env)), "-m", "pip", "install",
                                "--disable-pip-version-check", REQUIREMENT],
                               stdout=f, stderr=subprocess.STDOUT)
        if r.returncode:
            raise RuntimeError(f"pip install {REQUIREMENT} failed (see {pip_log})")
        ok.touch()
    return env_python(env)


def write_mjcf(out: Path, armature, damping, friction, urdf: Path | None = None,
               python: Path | None = None) -> Path:
    """Write the FR3 MJCF franka-sim loads: the URDF's links, joints and inertias, with joint
    armature (kg m^2), viscous damping (N m s/rad) and Coulomb friction loss (N m) per joint.
    """
    urdf = urdf or Path(__file__).resolve().parents[1] / "robots" / "fr3.urdf"
    python = python or ensure_env()
    args = [",".join(repr(float(v)) for v in a) for a in (armature, damping, friction)]
    r = subprocess.run([str(python), "-c", _MJCF, str(urdf), str(out), *args],
                       capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"writing the MJCF {out} failed: {r.stderr.strip()[-1500:]}")
    return Path(out)


class FrankaSim:
    """A franka-sim server process on ``host`` (a loopback address), port 1337.

    Use as a context manager (started on entry, stopped on exit) or call :meth:`start`
    and :meth:`stop`. :meth:`kill` ends it abruptly (the fault tests). Its log is
    ``self.log_path``. ``cpus``: the cores the server may run on (default: any), e.g. to
    keep it off the core of the loop under test, as a real FCI runs on its own computer.
    """

    def __init__(self, host: str, mjcf: Path, *, timeout: float = 60.0,
                 cpus: set[int] | None = None):
        if not (host.startswith("127.") or host == "localhost"):
            raise ValueError(f"host {host!r}: the simulator is bound to a loopback address only")
        if cpus is not None and not cpus:
            raise ValueError("cpus: an empty set of cores")
        self.host, self.mjcf, self.timeout = host, Path(mjcf), timeout
        self.cpus = sorted(cpus) if cpus else None
        self.proc: subprocess.Popen | None = None
        self.log_path = Path(tempfile.mkstemp(prefix="franka-sim-", suffix=".log")[1])

    def start(self) -> "FrankaSim":
        python = ensure_env()
        self._log = open(self.log_path, "w")
        cpus = [",".join(map(str, self.cpus))] if self.cpus else []
        self.proc = subprocess.Popen([str(python), "-c", _SERVER, self.host, str(self.mjcf), *cpus],
                                     stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        t0 = time.monotonic()
        while time.monotonic() - t0 < self.timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"franka-sim exited ({self.proc.returncode}): "
                                   f"{self.log_path.read_text()[-2000:]}")
            text = self.log_path.read_text()
            if "Server listening on" in text and "simulator (headless)" in text:
                time.sleep(0.3)  # the physics loop starts stepping
                return self
            time.sleep(0.1)
        self.stop()
        raise RuntimeError(f"franka-sim did not start within {self.timeout:g} s: "
                           f"{self.log_path.read_text()[-2000:]}")

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def kill(self) -> None:
        """End the server at once (SIGKILL), as a crash would."""
        if self.alive():
            self.proc.kill()
            self.proc.wait()

    def stop(self) -> None:
        if self.proc is None:
            return
        if self.alive():
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()

    def __enter__(self) -> "FrankaSim":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nsctrl.franka.simserver",
                                 description="Run franka-sim (FCI simulator) on a loopback "
                                             "address with the plant of a scenario's [plant].")
    ap.add_argument("--host", default="127.0.0.1", help="loopback address (default 127.0.0.1)")
    ap.add_argument("--scenario", default="fr3-pose", help="whose [plant] (default fr3-pose)")
    args = ap.parse_args(argv)
    from ..spec import load_scenario
    plant = load_scenario(args.scenario).plant
    out = Path(tempfile.mkdtemp(prefix="nsctrl-fr3-")) / "fr3.xml"
    write_mjcf(out, plant.armature, plant.damping, plant.friction)
    with FrankaSim(args.host, out) as sim:
        print(f"franka-sim on {args.host}:{PORT} (log {sim.log_path}); Ctrl-C stops it")
        try:
            while sim.alive():
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
