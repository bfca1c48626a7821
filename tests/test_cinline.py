"""The generated C's fmin/fmax helpers (derive/cinline.py): inline comparisons that give
libm's fmin/fmax bit for bit, so that the laws' numbers did not change when they stopped
calling libm (docs/performance.md, "Calls in the per-period code")."""

from __future__ import annotations

import re
import struct
import subprocess
from pathlib import Path

import pytest

from derive.cinline import INLINE_BODY, LIBM_BODY, inline_minmax
from tests.ci_policy import require_program

ROOT = Path(__file__).resolve().parents[1]
PANDA_C = next((ROOT / "generated").glob("nsctrl_urdf7_5abff9f28e5e.c"))
VALUES = ["0.0", "-0.0", "1.0", "-1.0", "1e-300", "-2.5", "3.0e300", "INFINITY", "-INFINITY", "NAN",
          "-NAN", "4.9e-324"]


def helper(code: str, name: str) -> str:
    m = re.search(rf"casadi_real casadi_{name}\(casadi_real x, casadi_real y\) \{{\n.*?\n\}}\n",
                  code, re.S)
    assert m, name
    return m.group(0).replace(f"casadi_{name}", f"inline_{name}")


def test_the_shipped_c_calls_no_libm_fmax():
    code = PANDA_C.read_text()
    assert "return fmax(x, y);" not in code and "return fmin(x, y);" not in code
    for name in ("fmax", "fmin"):
        assert INLINE_BODY[name] in helper(code, name)


def test_inline_minmax_rewrites_casadis_bodies_and_rejects_others():
    sig = "casadi_real casadi_fmax(casadi_real x, casadi_real y) {\n"
    known = sig + "/* Pre-c99 compatibility */\n" + LIBM_BODY["fmax"] + "\n}\n"
    assert inline_minmax(known) == sig + INLINE_BODY["fmax"] + "\n}\n"
    assert inline_minmax("int f(void);\n") == "int f(void);\n"  # no helper: unchanged
    with pytest.raises(RuntimeError, match="casadi_fmax"):
        inline_minmax(sig + "  return x > y ? x : y;\n}\n")


def test_the_helpers_equal_libm_bit_for_bit(tmp_path):
    """Every pair of VALUES (zeros of both signs, subnormal, infinities, NaNs): the helper's
    result has libm's bits, except a NaN's payload/sign (both results NaN is enough: C99
    gives a NaN no sign) and the tie of +0 and -0, where C99 lets fmax return either and the
    helper returns y (glibc 2.36's choice; checked against the helper's own rule)."""
    cc = require_program("cc", "apt-get install gcc")
    code = PANDA_C.read_text()
    src = tmp_path / "t.c"
    src.write_text("#include <math.h>\n#include <stdio.h>\n#include <string.h>\ntypedef double casadi_real;\n"
                   + helper(code, "fmax") + helper(code, "fmin")
                   + "int main(void) {\n  double v[] = {" + ", ".join(VALUES) + "};\n"
                   "  int n = sizeof v / sizeof v[0];\n"
                   "  for (int i = 0; i < n; ++i) for (int j = 0; j < n; ++j) {\n"
                   "    volatile double x = v[i], y = v[j];\n"
                   "    printf(\"%a %a %a %a %a %a\\n\", x, y, inline_fmax(x, y), fmax(x, y), inline_fmin(x, y), fmin(x, y));\n"
                   "  }\n  return 0;\n}\n")
    exe = tmp_path / "t"
    subprocess.run([cc, "-O2", "-std=c99", "-fno-builtin", str(src), "-o", str(exe), "-lm"], check=True)
    rows = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split("\n")[:-1]
    assert len(rows) == len(VALUES) ** 2
    bits = lambda s: struct.pack("<d", float.fromhex(s))  # noqa: E731
    for row in rows:
        x, y, imax, lmax, imin, lmin = row.split()
        for mine, libm in ((imax, lmax), (imin, lmin)):
            if "nan" in libm:
                assert "nan" in mine, row
            elif float.fromhex(x) == float.fromhex(y) == 0.0:
                assert bits(mine) == bits(y), row  # the tie: y
            else:
                assert bits(mine) == bits(libm), row


def test_the_rk4_steps_sin_and_cos_are_side_by_side():
    """The 7-joint arms' RK4 step takes sin q and cos q from one SX function whose C has
    each joint's cos right after its sin of the same variable (derive/codegen.py,
    ``sincos_fn``), the shape GCC merges into one sincos call; MX's sin and cos of the
    vector were two loops of 7 calls."""
    code = PANDA_C.read_text()
    m = re.search(r"/\* nsctrl_urdf7_5abff9f28e5e_sincos:\(i0\[7\]\)->\(o0\[14\]\) \*/\n.*?\n\}\n", code, re.S)
    assert m
    calls = re.findall(r"=(sin|cos)\((a\d+)\);", m.group(0))
    assert calls == [(f, v) for v in [c[1] for c in calls[::2]] for f in ("sin", "cos")]
    assert len(calls) == 14
    rk4 = re.search(r"/\* nsctrl_urdf7_5abff9f28e5e_rk4_rigid:.*?\n\}\n", code, re.S).group(0)
    assert "sin(" not in rk4 and "cos(" not in rk4
