"""The generated C's fmin/fmax helpers (derive/cinline.py): inline comparisons that give
libm's fmin/fmax bit for bit, so that the laws' numbers did not change when they stopped
calling libm (docs/performance.md, "Calls in the per-period code")."""

from __future__ import annotations

import re
import struct
import subprocess
from pathlib import Path

import pytest

from derive.cinline import INLINE_BODY, LIBM_BODY, READ, inline_minmax, nulls_at_entry, trust_args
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


STAGE = "nsctrl_urdf7_5abff9f28e5e_qdd_stage"
CALLER = ("/* g:(i0[2])->(o0) */\nstatic int casadi_f1(const casadi_real** arg, casadi_real** res, "
          "casadi_int* iw, casadi_real* w, int mem) {{\n  arg1[0]={a0};\n  arg1[1]={a1};\n"
          "  if (casadi_f0(arg1, res1, iw, w, 0)) return 1;\n  return 0;\n}}\n")
CALLEE = ("/* f:(i0,i1)->(o0) */\nstatic int casadi_f0(const casadi_real** arg, casadi_real** res, "
          "casadi_int* iw, casadi_real* w, int mem) {\n  a0=arg[0]? arg[0][0] : 0;\n"
          "  a1=arg[1]? arg[1][0] : 0;\n  return 0;\n}\n")


def run_driver(tmp_path, cc: str, driver: str, versions: dict) -> dict:
    """label -> what ``driver`` (a main.c) printed, compiled with each version of the Panda's C
    (label -> its text) at -O3 as the harness is, each in its own directory."""
    P = PANDA_C.stem
    out = {}
    for label, code in versions.items():
        d = tmp_path / label
        d.mkdir()
        (d / f"{P}.c").write_text(code)
        (d / f"{P}.h").write_text(PANDA_C.with_suffix(".h").read_text())
        (d / "main.c").write_text(driver)
        subprocess.run([cc, "-O3", "-fno-math-errno", "-std=c99", f"-I{d}", str(d / "main.c"),
                        str(d / f"{P}.c"), "-lm", "-o", str(d / "t")], check=True)
        out[label] = subprocess.run([str(d / "t")], capture_output=True, text=True, check=True).stdout
    return out


def stage_body(code: str) -> str:
    return re.search(rf"/\* {STAGE}:.*?\n\}}\n", code, re.S).group(0)


def test_trust_args_rewrites_only_checked_internal_functions():
    """A function whose every call passes work arrays reads arg[k][i]; a call with a slot
    set to 0 (CasADi's null input), or no call at all (an exported function), is refused;
    the caller's own reads and other functions are left as CasADi printed them."""
    code = CALLEE + CALLER.format(a0="w0", a1="w1") + CALLEE.replace("f:", "h:").replace("f0", "f9")
    out = trust_args(code, ["f", "absent"])
    assert "a0=arg[0][0];\n  a1=arg[1][0];" in out
    assert out.count("? arg[") == 2 and out.endswith(CALLEE.replace("f:", "h:").replace("f0", "f9"))
    with pytest.raises(RuntimeError, match="null argument"):
        trust_args(CALLEE + CALLER.format(a0="w0", a1="0"), ["f"])
    with pytest.raises(RuntimeError, match="not called"):
        trust_args(CALLEE, ["f"])


SHIPPED_C = sorted(p for p in (ROOT / "generated").glob("nsctrl_*.c") if not p.name.endswith("_registry.c"))


@pytest.mark.parametrize("path", SHIPPED_C, ids=lambda p: p.stem)
def test_every_shipped_rk4_calls_its_stage_without_null_tests(path):
    """Every shipped arm's RK4 step (both forms, rigid and with friction) calls its
    forward-dynamics stage 4 times (derive/codegen.py, ``add_rk4``), and the stage has none of
    CasADi's null tests left; the RK4 step itself, called from outside, keeps them."""
    code, prefix = path.read_text(), path.stem
    m = re.search(rf"/\* {prefix}_qdd_stage:.*?\n(static int (casadi_f\d+)\(.*?\n\}}\n)", code, re.S)
    assert m and "? arg[" not in m.group(1) and "=arg[6][0];" in m.group(1)
    for kind in ("rigid", "friction"):
        rk4 = re.search(rf"/\* {prefix}_rk4_{kind}:.*?\n\}}\n", code, re.S).group(0)
        assert rk4.count(f"if ({m.group(2)}(arg1, res1, iw, w, 0)) return 1;") == 4
        assert "w01 = arg[3] ? arg[3][0] : 0;" in rk4  # dt, read as CasADi prints it


@pytest.mark.slow
def test_the_stage_without_null_tests_gives_the_same_bits(tmp_path):
    """The shipped Panda C and the same C with the stage's reads put back to CasADi's
    ``arg[k]? arg[k][i] : 0`` give the same RK4 step bit for bit (the reads are the same
    numbers; the same compiler and flags), over 50 seeded random states, torques and
    parameter vectors (rigid and with friction, so both forms of the step)."""
    cc = require_program("cc", "apt-get install gcc")
    code = PANDA_C.read_text()
    body = stage_body(code)
    undone = code.replace(body, re.sub(r"arg\[(\d+)\]\[(\d+)\]", r"arg[\1]? arg[\1][\2] : 0",
                                       body.replace("const casadi_real** arg", "CONST_ARG")).replace(
        "CONST_ARG", "const casadi_real** arg"))
    assert READ.search(stage_body(undone)) and undone != code
    P = "nsctrl_urdf7_5abff9f28e5e"
    driver = (f'#include <stdio.h>\n#include <stdlib.h>\n#include "{P}.h"\n'
              "static double U(double a, double b) { return a + (b - a) * rand() / RAND_MAX; }\n"
              "int main(void) {\n  casadi_int na, nr, ni, nw;\n"
              f"  {P}_rk4_work(&na, &nr, &ni, &nw);\n"
              "  const casadi_real **arg = calloc(na, sizeof *arg); casadi_real **res = calloc(nr, sizeof *res);\n"
              "  casadi_int *iw = calloc(ni + 1, sizeof *iw); casadi_real *w = calloc(nw, sizeof *w);\n"
              "  double q[7], dq[7], tau[7], dt = 1e-4, p[102], q1[7], dq1[7];\n  srand(7);\n"
              "  for (int k = 0; k < 50; ++k) {\n"
              "    for (int i = 0; i < 7; ++i) { q[i] = U(-3, 3); dq[i] = U(-2, 2); tau[i] = U(-10, 10); }\n"
              # p: m (7), c (21), I (42, xx xy xz yy yz zz), payload m, c, I (10), g0, armature,
              # damping, friction (7 each): physically plausible values, friction 0 every other state
              "    for (int i = 0; i < 102; ++i) p[i] = U(0.0, 1.0);\n"
              "    for (int i = 7; i < 28; ++i) p[i] = U(-0.1, 0.1);\n"
              "    for (int i = 28; i < 70; ++i) p[i] = (i - 28) % 6 == 0 || (i - 28) % 6 == 3 || (i - 28) % 6 == 5"
              " ? U(0.05, 0.15) : U(-0.01, 0.01);\n"
              "    p[80] = 9.81; if (k % 2) for (int i = 95; i < 102; ++i) p[i] = 0.0;\n"
              "    arg[0] = q; arg[1] = dq; arg[2] = tau; arg[3] = &dt; arg[4] = p; res[0] = q1; res[1] = dq1;\n"
              f"    if ({P}_rk4(arg, res, iw, w, 0)) return 1;\n"
              '    for (int i = 0; i < 7; ++i) printf("%a %a\\n", q1[i], dq1[i]);\n  }\n  return 0;\n}\n')
    out = run_driver(tmp_path, cc, driver, {"shipped": code, "undone": undone})
    assert len(out["shipped"].split("\n")) == 50 * 7 + 1
    assert out["shipped"] == out["undone"]


EXPORTED = ("/* f:(i0[2],i1)->(o0[2]) */\nstatic int casadi_f0(const casadi_real** arg, casadi_real** res, "
            "casadi_int* iw, casadi_real* w, int mem) {\n  casadi_real a0, a1;\n"
            "  a0=arg[0]? arg[0][1] : 0;\n  a1=arg[1]? arg[1][0] : 0;\n  a0=(a0*a1);\n"
            "  if (res[0]!=0) res[0][0]=a0;\n  if (res[0]!=0) res[0][1]=a1;\n  return 0;\n}\n\n"
            "CASADI_SYMBOL_EXPORT int f(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
            "casadi_real* w, int mem){\n  return casadi_f0(arg, res, iw, w, mem);\n}\n")


def test_nulls_at_entry_moves_the_tests_to_the_entry():
    """The body reads arg[k][i] and writes res[k][i] unconditionally; the exported entry points
    null inputs at zeros and null outputs at its scratch array; a function not in the code, or
    one the C calls from inside as well, is left alone; a body with a call is refused."""
    out = nulls_at_entry(EXPORTED, {"f": ([2, 1], [2]), "absent": ([1], [1])})
    assert "a0=arg[0][1];\n  a1=arg[1][0];" in out and "  res[0][0]=a0;\n  res[0][1]=a1;" in out
    assert "? arg[" not in out.split("CASADI_SYMBOL_EXPORT")[0] and "!=0" not in out
    assert "static const casadi_real zero[2] = {0};" in out and "casadi_real unused[2];" in out
    assert "a[k] = arg[k] ? arg[k] : zero;" in out and "r[k] = res[k] ? res[k] : unused;" in out
    assert out.endswith("  return casadi_f0(a, r, iw, w, mem);\n}\n")
    with pytest.raises(RuntimeError, match="straight-line"):
        nulls_at_entry(EXPORTED.replace("  a0=(a0*a1);", "  casadi_f3(arg1, res1, iw, w, 0);"), {"f": ([2, 1], [2])})
    inside = EXPORTED + "int g(void) { return casadi_f0(0, 0, 0, 0, 0); }\n"
    assert nulls_at_entry(inside, {"f": ([2, 1], [2])}) == inside  # its caller may pass 0
    with pytest.raises(RuntimeError, match="exported wrapper"):
        nulls_at_entry(EXPORTED.replace("w, mem);\n}", "w, 1);\n}"), {"f": ([2, 1], [2])})


def null_tests_put_back(code: str, name: str) -> str:
    """``code`` with ``name``'s body reading and writing as CasADi printed it and its plain
    exported wrapper (what :func:`nulls_at_entry` changed, undone)."""
    m = re.search(rf"/\* {name}:.*?\nstatic int (casadi_f\d+)\(.*?\n\}}\n", code, re.S)
    body = m.group(0).split("{", 1)
    body[1] = re.sub(r"(res\[(\d+)\]\[\d+\]=)", r"if (res[\2]!=0) \1",
                     re.sub(r"arg\[(\d+)\]\[(\d+)\]", r"arg[\1]? arg[\1][\2] : 0", body[1]))
    code = code.replace(m.group(0), "{".join(body))
    head = (f"CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, "
            "casadi_int* iw, casadi_real* w, int mem){\n")
    entry = re.search(re.escape(head) + r".*?\n\}\n", code, re.S).group(0)
    return code.replace(entry, head + f"  return {m.group(1)}(arg, res, iw, w, mem);\n}}\n")


@pytest.mark.slow
def test_the_laws_with_nulls_at_entry_give_casadis_bits(tmp_path):
    """The Panda's pose PID step as shipped and with CasADi's null tests put back, compiled
    alike: the same outputs bit for bit over 30 seeded random inputs; with a null state s the
    outputs of an s of zeros; with a null y, tau and s_next of the full call and nothing
    written through the null pointer."""
    cc = require_program("cc", "apt-get install gcc")
    P = "nsctrl_urdf7_5abff9f28e5e"
    name = f"{P}_pid_pose_step"
    code = PANDA_C.read_text()
    undone = null_tests_put_back(code, name)
    assert undone != code and READ.search(undone.split(f"/* {name}:")[1].split("\n}\n")[0])
    driver = (f'#include <stdio.h>\n#include <stdlib.h>\n#include <string.h>\n#include "{P}.h"\n'
              "static double U(double a, double b) { return a + (b - a) * rand() / RAND_MAX; }\n"
              "static void show(const double *v, int n) { for (int i = 0; i < n; ++i) printf(\"%a \", v[i]); printf(\"\\n\"); }\n"
              "int main(void) {\n  casadi_int na, nr, ni, nw;\n"
              f"  {P}_pid_pose_step_work(&na, &nr, &ni, &nw);\n"
              "  const casadi_real **arg = calloc(na, sizeof *arg); casadi_real **res = calloc(nr, sizeof *res);\n"
              "  casadi_int *iw = calloc(ni + 1, sizeof *iw); casadi_real *w = calloc(nw + 1, sizeof *w);\n"
              "  double t, q[7], dq[7], s[27], z[27] = {0}, r[48], p[102], c[99], tau[7], sn[27], y[57];\n"
              "  srand(19);\n"
              "  for (int k = 0; k < 30; ++k) {\n"
              "    t = U(0, 10);\n"
              "    for (int i = 0; i < 7; ++i) { q[i] = U(-2, 2); dq[i] = U(-1, 1); }\n"
              "    for (int i = 0; i < 27; ++i) s[i] = U(-0.1, 0.1);\n"
              "    for (int i = 0; i < 48; ++i) r[i] = U(-1, 1);\n"
              "    for (int i = 0; i < 102; ++i) p[i] = U(0.01, 1);\n"
              "    for (int i = 0; i < 99; ++i) c[i] = U(0.5, 50);\n"
              "    const double *in[7] = {&t, q, dq, s, r, p, c};\n"
              "    for (int i = 0; i < 7; ++i) arg[i] = in[i];\n"
              "    res[0] = tau; res[1] = sn; res[2] = y;\n"
              f"    if ({name}(arg, res, iw, w, 0)) return 1;\n"
              "    show(tau, 7); show(sn, 27); show(y, 57);\n"
              "    arg[3] = 0;\n"
              f"    if ({name}(arg, res, iw, w, 0)) return 1;\n"
              "    show(tau, 7); show(sn, 27); show(y, 57);\n"
              "    arg[3] = z;\n"
              f"    if ({name}(arg, res, iw, w, 0)) return 1;\n"
              "    show(tau, 7); show(sn, 27); show(y, 57);\n"
              "    arg[3] = s; res[2] = 0; memset(tau, 0, sizeof tau); memset(sn, 0, sizeof sn);\n"
              f"    if ({name}(arg, res, iw, w, 0)) return 1;\n"
              "    show(tau, 7); show(sn, 27);\n"
              "  }\n  return 0;\n}\n")
    out = run_driver(tmp_path, cc, driver, {"shipped": code, "undone": undone})
    rows = out["shipped"].split("\n")
    assert len(rows) == 30 * 11 + 1 and out["shipped"] == out["undone"]
    for k in range(30):
        full, null_s, zero_s, null_y = rows[11 * k:11 * k + 3], rows[11 * k + 3:11 * k + 6], \
            rows[11 * k + 6:11 * k + 9], rows[11 * k + 9:11 * k + 11]
        assert null_s == zero_s and null_y == full[:2]
        assert full != zero_s  # the state matters: the comparison above is not vacuous
