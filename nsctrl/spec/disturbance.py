"""What the simulated plant does that the controller does not know: ``[disturbance]``,
``[noise]`` and ``[plant]`` of a scenario (docs/studies.md lists them).
"""

from __future__ import annotations

from dataclasses import dataclass

from .reader import (MISSING, NONNEGATIVE, POSITIVE, Table, Where, integer, number, per_joint, text,
                     vector)

__all__ = ["Load", "Disturbance", "Noise", "PlantError", "read_disturbances"]


@dataclass(frozen=True)
class Load:
    """A disturbance over the interval [start, stop): a step, or a sine of ``frequency``.

    Attributes
    ----------
    kind : str
        ``"step"`` (constant ``amplitude``) or ``"sine"`` (``amplitude sin(2 pi f (t - start))``).
    amplitude : tuple of float
        A tip force in the base frame (N; 2 planar, 3 spatial) or one torque per joint (N m).
    start, stop : float
        The interval, s (0 <= start < stop).
    frequency : float
        Hz, > 0 for a sine (0 for a step).
    """

    kind: str
    amplitude: tuple[float, ...]
    start: float
    stop: float
    frequency: float = 0.0


@dataclass(frozen=True)
class Disturbance:
    """External disturbances on the simulated plant (``[disturbance.tip_force]``,
    ``[disturbance.joint_torque]``); the controller does not know them."""

    tip_force: Load | None = None
    joint_torque: Load | None = None


@dataclass(frozen=True)
class Noise:
    """Seeded white noise on the measured q (rad) and dq (rad/s), standard deviation per joint."""

    q_std: tuple[float, ...]
    dq_std: tuple[float, ...]
    seed: int = 0


@dataclass(frozen=True)
class PlantError:
    """The simulated plant differs from the controller's model: masses and inertias scaled
    per link or body, (URDF arms) a payload at the tip the controller does not know, and
    per joint the drive's armature (kg m^2, added to the diagonal of R), viscous damping
    (N m s/rad) and Coulomb friction (N m) of the plant (docs/franka.md)."""

    mass_scale: tuple[float, ...]
    inertia_scale: tuple[float, ...]
    payload: object = None
    armature: tuple[float, ...] = ()
    damping: tuple[float, ...] = ()
    friction: tuple[float, ...] = ()



def read_load(value: object, where: Where, amplitude: str, n: int, duration: float) -> Load:
    t = Table(value, where, ("kind", amplitude, "start", "stop", "frequency"))
    kind = t.get("kind", text, default="step", choices=("step", "sine"))
    start = t.get("start", number, default=0.0, check=NONNEGATIVE)
    stop = t.get("stop", number, default=duration,
                 check=(lambda x: x > start, f"must be > start = {start!r}"))
    freq = t.get("frequency", number, default=0.0, check=NONNEGATIVE)
    if kind == "sine" and freq <= 0:
        raise (where / "frequency").error(value.get("frequency", MISSING), "a sine needs a frequency > 0 (Hz)")
    if kind == "step" and freq:
        raise (where / "frequency").error(freq, 'only for kind = "sine"')
    what = ("x, y" if n == 2 else "x, y, z") if amplitude == "force" else "one per joint"
    return Load(kind, t.get(amplitude, vector, n=n, what=what), start, stop, freq)


def read_disturbances(t: Table, robot, n: int, duration: float):
    """``[disturbance]``, ``[noise]`` and ``[plant]`` of the scenario table ``t`` for ``robot``
    (a RobotSpec) of ``n`` joints; returns (Disturbance, Noise or None, PlantError or None)."""
    dt = t.table("disturbance", ("tip_force", "joint_torque"))
    dim = robot.position_dim
    disturbance = Disturbance(
        tip_force=dt.get("tip_force", read_load, default=None, amplitude="force", n=dim, duration=duration),
        joint_torque=dt.get("joint_torque", read_load, default=None, amplitude="torque", n=n,
                            duration=duration))
    noise = None
    if "noise" in t:
        nt = t.table("noise", ("q_std", "dq_std", "seed"))
        noise = Noise(q_std=nt.get("q_std", per_joint, default=(0.0,) * n, n=n, check=NONNEGATIVE),
                      dq_std=nt.get("dq_std", per_joint, default=(0.0,) * n, n=n, check=NONNEGATIVE),
                      seed=nt.get("seed", integer, default=0,
                                  check=(lambda x: 0 <= x < 2**63, "must be in 0 .. 2**63 - 1")))
    plant = None
    if "plant" in t:
        pt = t.table("plant", ("mass_scale", "inertia_scale", "payload", "armature", "damping",
                               "friction"))
        payload = robot.read_payload(pt.d["payload"], pt.where / "payload") if "payload" in pt else None
        plant = PlantError(
            mass_scale=pt.get("mass_scale", per_joint, default=(1.0,) * n, n=n, check=POSITIVE),
            inertia_scale=pt.get("inertia_scale", per_joint, default=(1.0,) * n, n=n,
                                 check=POSITIVE),
            payload=payload,
            **{k: pt.get(k, per_joint, default=(0.0,) * n, n=n, check=NONNEGATIVE)
               for k in ("armature", "damping", "friction")})
    return disturbance, noise, plant

