"""The chapter's planar arm and the Panda as MuJoCo models (benchmark-only; ``pip install mujoco``).

The arm moves in the vertical x-y plane with gravity along -y (docs/interpretation.md section 1,
Table 1): n hinge joints about z, link i's frame at the end of link i-1, its centre
of mass at (lc_i, 0, 0) with mass m_i and inertia I_i about z. The x and y principal
inertias are set equal to I_i: they do not act in planar z-rotation, and equal
values satisfy MuJoCo's triangle inequality. No geoms (nothing to collide), contacts
and constraints disabled, no damping, no armature, no joint limits; a motor
actuator (gear 1) per joint so that ``ctrl`` is the joint torque; integrator RK4
with the scenario's plant step (Ts / substeps = 1e-4 s for the paper scenario).

The Panda (:func:`panda_model`) is MuJoCo's own URDF import of nsctrl's
``nsctrl/robots/panda.urdf`` (no geometry in it), with the two finger joints made
fixed (nsctrl locks them at zero and carries the fingers with link 7; MuJoCo's
``fusestatic`` then merges hand, fingers and flange into link 7 itself), so it has
the same 7 hinges; the options set as for the planar arm (RK4, 1e-4 s, gravity
(0, 0, -g0), contacts, constraints and joint limits off, no damping or armature) and
a motor per joint.

``tests/test_bench_baseline.py`` checks that MuJoCo's inertia matrix (``mj_fullM``)
and bias forces (``qfrc_bias``) equal nsctrl's ``Robot.R`` and ``Robot.h``, for both.
"""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

PANDA_URDF = Path(__file__).resolve().parents[1] / "nsctrl" / "robots" / "panda.urdf"
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def mjcf(spec, timestep: float = 1e-4) -> str:
    """MJCF text of the planar arm of a :class:`nsctrl.spec.PlanarRobotSpec`."""
    def num(x):
        return repr(float(x))

    lines = [
        f'<mujoco model="{spec.name}-planar-{spec.n}">',
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        f'  <option timestep="{num(timestep)}" integrator="RK4" gravity="0 {num(-spec.gravity)} 0">',
        '    <flag contact="disable" constraint="disable" frictionloss="disable" limit="disable"'
        ' equality="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    indent, close = "    ", []
    for i in range(spec.n):
        pos = "0 0 0" if i == 0 else f"{num(spec.lengths[i - 1])} 0 0"
        inertia = num(spec.inertias[i])
        lines += [
            f'{indent}<body name="link{i + 1}" pos="{pos}">',
            f'{indent}  <joint name="joint{i + 1}" type="hinge" axis="0 0 1" damping="0" armature="0"/>',
            f'{indent}  <inertial pos="{num(spec.com[i])} 0 0" mass="{num(spec.masses[i])}"'
            f' diaginertia="{inertia} {inertia} {inertia}"/>',
        ]
        close.append(f"{indent}</body>")
        indent += "  "
    lines += [f'{indent}<site name="tip" pos="{num(spec.lengths[-1])} 0 0"/>']
    lines += list(reversed(close))
    lines += ["  </worldbody>", "  <actuator>"]
    lines += [f'    <motor name="tau{i + 1}" joint="joint{i + 1}" gear="1"/>' for i in range(spec.n)]
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


def model(spec, timestep: float = 1e-4):
    """The compiled ``mujoco.MjModel`` of :func:`mjcf`."""
    import mujoco

    return mujoco.MjModel.from_xml_string(mjcf(spec, timestep))


def inertia_and_bias(m, q, dq):
    """(M(q), qfrc_bias(q, dq)) from MuJoCo: ``mj_fullM`` and C(q, dq) dq + g(q)."""
    import mujoco

    d = mujoco.MjData(m)
    d.qpos[:] = q
    d.qvel[:] = dq
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    if hasattr(d, "qM"):          # MuJoCo 3: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(m, M, d.qM)
    else:                         # MuJoCo 4: mj_fullM(m, d, dst)
        mujoco.mj_fullM(m, d, M)
    return M, d.qfrc_bias.copy()


def panda_urdf(path=PANDA_URDF, locked=PANDA_FINGERS) -> str:
    """The URDF text for MuJoCo: the joints ``locked`` made fixed (at their zero position,
    their axis, limit and mimic dropped) and a ``<mujoco><compiler>`` element: visuals
    discarded, bodies on fixed joints fused into their parent, inertias as in the file."""
    root = ET.fromstring(Path(path).read_text())
    found = set()
    for j in root.findall("joint"):
        if j.get("name") in locked:
            found.add(j.get("name"))
            j.set("type", "fixed")
            for tag in ("axis", "limit", "mimic", "dynamics"):
                for e in j.findall(tag):
                    j.remove(e)
    if found != set(locked):
        raise ValueError(f"{path}: no joint(s) {sorted(set(locked) - found)}")
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", discardvisual="true", fusestatic="true", balanceinertia="false")
    return ET.tostring(root, encoding="unicode")


def panda_model(gravity: float = 9.81, timestep: float = 1e-4, path=PANDA_URDF):
    """The compiled ``mujoco.MjModel`` of the bare Panda (:func:`panda_urdf`), one motor
    (gear 1, no limits) per hinge so that ``ctrl`` is the joint torque."""
    import mujoco

    spec = mujoco.MjSpec.from_string(panda_urdf(path))
    opt = spec.option
    opt.timestep = timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    opt.gravity = [0.0, 0.0, -gravity]
    off = mujoco.mjtDisableBit
    opt.disableflags |= (off.mjDSBL_CONTACT | off.mjDSBL_CONSTRAINT | off.mjDSBL_LIMIT
                         | off.mjDSBL_EQUALITY | off.mjDSBL_FRICTIONLOSS)
    for j in spec.joints:
        j.armature, j.damping = 0.0, np.zeros_like(j.damping)
        spec.add_actuator(name=f"tau_{j.name}", target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    return spec.compile()


def rollout_per_step(spec, q0, n_steps: int, trials: int, timestep: float = 1e-4) -> list[float]:
    """Seconds per step of ``mujoco.rollout`` of the bare planar arm (zero torque), one per
    trial (:func:`rollout_model_per_step` of :func:`model`)."""
    return rollout_model_per_step(model(spec, timestep), q0, n_steps, trials)


def rollout_model_per_step(m, q0, n_steps: int, trials: int) -> list[float]:
    """Seconds per step of ``mujoco.rollout`` of the model m (zero torque), one per trial.

    One rollout of ``n_steps`` steps from (q0, 0) per trial, single-threaded (one
    MjData), outputs preallocated so that (apart from its argument checks, once per
    rollout) only MuJoCo's stepping is timed.
    """
    import mujoco
    from mujoco import rollout

    d = mujoco.MjData(m)
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    nstate = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    x0 = np.zeros((1, nstate))
    mujoco.mj_getState(m, d, x0[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ctrl = np.zeros((1, n_steps, m.nu))
    state = np.zeros((1, n_steps, nstate))
    sensordata = np.zeros((1, n_steps, m.nsensordata))
    rollout.rollout(m, d, x0, ctrl, state=state, sensordata=sensordata)  # warm-up
    out = []
    for _ in range(trials):
        t0 = time.perf_counter()
        rollout.rollout(m, d, x0, ctrl, state=state, sensordata=sensordata)
        out.append((time.perf_counter() - t0) / n_steps)
    return out
