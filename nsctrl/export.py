"""Export a scenario's numbers as a C header for the generated controller.

``python -m nsctrl.export [SCENARIO] [--controller pid|nso] [--out FILE]`` writes
the robot parameters p, the controller parameters c, the (constant) command r, q(0), dq(0),
Ts, the number
of periods, the sizes and block offsets of the vectors (docs/controller.md) and
macros naming the generated functions of the chosen controller
(``NSCTRL_STEP``, ``NSCTRL_INIT``, ...), so that a C program such as
``examples/control_loop.c`` is the same for every scenario and controller.
Numbers are written with ``repr(float)``, which reads back to the same double.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

import numpy as np

from .spec import ConfigError, Scenario, load_scenario
from .controller import loop_vectors, nominal_inertia
from .dob import dob_margin
from .library import offset
from .model import Robot

PER_LINE = 4  # numbers per line in the arrays


def _number(x: float) -> str:
    return repr(float(x))


def _comment(text: str) -> str:
    """Text made safe inside a C block comment."""
    return text.replace("*/", "* /")


def _array(name: str, values, layout=None, ctype="double", note: str = "") -> list[str]:
    """``static const double name[] = {...};``, one commented group per block of ``layout``."""
    fmt = str if ctype == "int" else _number
    values = [int(v) if ctype == "int" else float(v) for v in np.asarray(values).reshape(-1)]
    layout = layout or [(None, len(values))]
    assert sum(size for _, size in layout) == len(values)
    lines = [f"static const {ctype} {name}[{len(values)}] = {{" + (f"  /* {note} */" if note else "")]
    k = 0
    for block, size in layout:
        if block is not None:
            lines.append(f"    /* [{k}] {block} ({size}) */")
        for i in range(k, k + size, PER_LINE):
            chunk = values[i:min(i + PER_LINE, k + size)]
            lines.append("    " + ", ".join(map(fmt, chunk)) + ",")
        k += size
    lines.append("};")
    return lines


def _define(name: str, value, note: str = "") -> str:
    line = f"#define {name:<22} {value}"
    return f"{line:<40} /* {note} */" if note else line


def _offsets(vector: str, layout) -> list[str]:
    """``#define NSCTRL_<V>_<BLOCK> offset`` for each block of a layout."""
    lines, seen = [], set()
    for block, size in layout:
        macro = f"NSCTRL_{vector}_{block.upper()}"
        assert macro not in seen, macro
        seen.add(macro)
        lines.append(_define(macro, offset(layout, block), f"{block} ({size})"))
    return lines


def c_header(scenario: Scenario, command: str | None = None) -> str:
    """The C header with ``scenario``'s numbers for its selected controller (``pid`` or ``nso``).

    Parameters
    ----------
    scenario : Scenario
        The scenario; its selected controller must be ``pid`` or ``nso``.
    command : str, optional
        The command named in the banner (default: the ``python -m nsctrl.export``
        command that writes this header).

    Raises
    ------
    ValueError
        If the selected controller is not a generated sampled controller.
    """
    model = Robot(scenario.robot)
    vec = loop_vectors(scenario, model)  # ValueError for a torque-level controller
    lib = model.lib
    c, kind, man, quantum = vec.c, vec.law, lib.manifest, vec.quantum
    prefix, n = lib.prefix, scenario.n
    lay, robot_lay = vec.layouts, lib.layout("robot")
    ns, ny = (lib.size(kind, v) for v in ("s", "y"))
    margin = dob_margin(model, nominal_inertia(scenario, model), scenario.Ts, scenario.dob.g_dis,
                        scenario.q0).margin
    if command is None:
        command = f"python -m nsctrl.export {shlex.quote(scenario.name)} --controller {scenario.controller}"
    guard = "NSCTRL_SCENARIO_H"
    lines = [
        "/* GENERATED FILE - DO NOT EDIT.",
        f" * The numbers of scenario {scenario.name!r} for the generated {kind} controller",
        f" * ({_comment(scenario.description)}).",
        f" * Written by: {_comment(command)}",
        f" * For {prefix}.c/.h (derive sha256 {man['derive_sha256'][:16]}...);",
        " * vector layouts: docs/controller.md and the manifest " f"{prefix}.json.",
        f" * Joint observer sampling margin at q(0): Ts g_dis rho(J_n R(q0)^-1) = {margin:.3f}",
        " * (forward Euler: stable only below 2; check the whole run with python -m nsctrl.check).",
        " */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        _define("NSCTRL_GENERATED_H", f'"{prefix}.h"', "the generated functions"),
        _define("NSCTRL_N", n, "joints"),
        _define("NSCTRL_TS", _number(scenario.Ts), "sampling period, s"),
        _define("NSCTRL_N_PERIODS", scenario.n_periods, "round(duration / Ts)"),
        _define("NSCTRL_SUBSTEPS", scenario.substeps, "plant RK4 steps per period (simulation)"),
        _define("NSCTRL_NP", len(model.p), "robot parameters p"),
        _define("NSCTRL_NC", len(c), "controller parameters c"),
        _define("NSCTRL_NR", len(vec.command.r0), "command r (constant; docs/controller.md)"),
        _define("NSCTRL_NS", ns, "controller state s"),
        _define("NSCTRL_NY", ny, "diagnostics y"),
        "",
        f"/* The generated functions of the {kind} controller and of the plant (RK4 of (1)). */",
    ]
    for macro, name in (("INIT", lib.name(kind, "init")), ("STEP", lib.name(kind, "step")),
                        ("PLANT", "rk4")):
        lines += [_define(f"NSCTRL_{macro}", lib.c_name(name)),
                  _define(f"NSCTRL_{macro}_WORK", f"{lib.c_name(name)}_work")]
    lines += ["", "/* Offsets of the blocks of c, s and y. */"]
    lines += (_offsets("C", lay["c"]) + _offsets("R", lay["r"]) + _offsets("S", lay["s"])
              + _offsets("Y", lay["y"]))
    lines += ["", "/* Robot parameters p (SI units), the same layout for plant and controller. */"]
    lines += _array("nsctrl_p", model.p, robot_lay)
    lines += ["", f"/* Controller parameters c of {lib.c_name(lib.name(kind, 'step'))}. */"]
    lines += _array("nsctrl_c", c, lay["c"])
    lines += ["", "/* The command r at t = 0 (a moving command changes it every period). */"]
    lines += _array("nsctrl_r", vec.command.r0, lay["r"])
    lines += [""]
    lines += _array("nsctrl_q0", scenario.q0, note="initial joint angles, rad")
    lines += _array("nsctrl_dq0", scenario.dq0, note="initial joint velocities, rad/s")
    lines += _array("nsctrl_quantum", quantum, note="encoder quantum of q, rad (0: exact)")
    tracked = scenario.tracked
    lines += ["", _define("NSCTRL_N_TRACKED", len(tracked), "joints with a command (K_P or K_I > 0)")]
    lines += _array("nsctrl_tracked", tracked or [-1], ctype="int", note="0-based")
    lines += ["", f"#endif /* {guard} */", ""]
    return "\n".join(lines)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory and os.replace."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "x", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(prog="python -m nsctrl.export", description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="paper",
                    help="shipped scenario name or .toml path (default: paper)")
    ap.add_argument("--controller", choices=("pid", "nso"),
                    help="controller of the scenario (default: the scenario's)")
    ap.add_argument("--out", type=Path, help="output file (default: stdout)")
    args = ap.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario, controller=args.controller)
        text = c_header(scenario, shlex.join(["python", "-m", "nsctrl.export", *argv]))
    except (ConfigError, ValueError) as exc:  # a bad scenario, or a controller that is not generated
        print(f"{ap.prog}: error: {(str(exc).splitlines() or [repr(exc)])[0]}", file=sys.stderr)
        return 2
    if args.out is None:
        sys.stdout.write(text)
        return 0
    try:
        write_atomic(args.out, text)
    except OSError as exc:
        print(f"{ap.prog}: error: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
