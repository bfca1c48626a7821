"""Rewrites of CasADi's generated C that keep its numbers: the fmin/fmax helpers made inline
comparisons (:func:`inline_minmax`), the null tests of the input reads dropped in the
functions only the generated C itself calls with work arrays (:func:`trust_args`), and an
exported function's null arguments resolved once at its entry instead of at every read and
write (:func:`nulls_at_entry`).

CasADi's C calls libm's ``fmax`` and ``fmin`` from its helpers ``casadi_fmax`` and
``casadi_fmin`` (under C99), and compilers keep that a call on x86-64 unless
``-ffinite-math-only`` (IEEE fmax has no single instruction there). In the middle of a
law's long straight-line code every call makes the compiler save and restore all the
live floating-point registers (the System V ABI has no callee-saved ones): the Panda's
pose laws made 55 such calls a period (the joint-limit term, the torque clip, the
rotation log, the command's guards), 10-20 % of a law's time (docs/performance.md,
"Calls in the per-period code").

:func:`inline_minmax` replaces the two bodies by comparisons with libm's result for
every input: ``x > y || y != y ? x : y`` is ``fmax(x, y)`` for ordered x, y (y on a tie,
as glibc, which C99 leaves open for +0/-0), and with one NaN it returns the other operand
(C99 F.9.9.2), both NaN a NaN. The same for ``fmin`` with ``<``. The generated numbers
are therefore unchanged bit for bit.
"""

from __future__ import annotations

import re

# CasADi 3.6's helper bodies, exactly as it prints them
LIBM_BODY = {
    "fmax": "#if __STDC_VERSION__ < 199901L\n  return x>y ? x : y;\n#else\n  return fmax(x, y);\n#endif",
    "fmin": "#if __STDC_VERSION__ < 199901L\n  return x<y ? x : y;\n#else\n  return fmin(x, y);\n#endif",
}
INLINE_BODY = {
    "fmax": "  return x > y || y != y ? x : y; /* fmax(x, y) without a call (derive/cinline.py) */",
    "fmin": "  return x < y || y != y ? x : y; /* fmin(x, y) without a call (derive/cinline.py) */",
}


def inline_minmax(code: str) -> str:
    """``code`` (CasADi's C of one model) with ``casadi_fmax``/``casadi_fmin`` as inline
    comparisons instead of calls of libm's fmax/fmin (the same result for every input).

    Raises RuntimeError if a helper is defined but its body is not CasADi's known one (a
    CasADi version printing another body must be looked at, not silently left calling libm).
    """
    for name, body in LIBM_BODY.items():
        sig = f"casadi_real casadi_{name}(casadi_real x, casadi_real y) {{\n"
        if sig not in code:
            continue
        old = sig + "/* Pre-c99 compatibility */\n" + body
        if code.count(old) != 1:
            raise RuntimeError(f"derive/cinline.py: casadi_{name}'s body in CasADi's C is not the known one")
        code = code.replace(old, sig + INLINE_BODY[name])
    return code


READ = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")


def _defined(code: str, name: str):
    """(C name casadi_fN, start, end) of the function CasADi printed for ``name``, or None."""
    m = re.search(rf"/\* {re.escape(name)}:\(.*\n(static int (casadi_f\d+)\(const casadi_real\*\* arg)", code)
    if m is None:
        return None
    end = code.index("\n}\n", m.end())
    return m.group(2), m.start(1), end


def _inputs(code: str, name: str) -> int:
    return len(re.search(rf"/\* {re.escape(name)}:\((.*?)\)->", code).group(1).split(","))


def _check_calls(code: str, cname: str, n_in: int) -> int:
    """Raise unless every call of ``cname`` passes arg1 with each of its n_in slots last set to
    a pointer that is not 0 in the calling function; the number of calls."""
    calls = 0
    for fn in re.split(r"\nstatic int |\nint |\nCASADI_SYMBOL_EXPORT int ", code):
        slots: dict[int, str] = {}
        for line in fn.split("\n"):
            m = re.match(r"\s*arg1\[(\d+)\]=(.*);$", line)
            if m:
                slots[int(m.group(1))] = m.group(2)
            if f"{cname}(" not in line or line.startswith(cname):
                continue
            if f"{cname}(arg1, res1, iw, w, 0)" not in line or any(slots.get(k, "0") == "0" for k in range(n_in)):
                raise RuntimeError(f"derive/cinline.py: a call of {cname} may pass a null argument: {line.strip()}")
            calls += 1
    return calls


def trust_args(code: str, names) -> str:
    """``code`` with the functions ``names`` reading their inputs without CasADi's null test.

    CasADi's C reads an input entry as ``arg[k]? arg[k][i] : 0`` (a null pointer is an input
    of zeros). In a long straight-line function GCC duplicates the code after those tests
    (jump threading, tail duplication): the Panda's forward-dynamics stage compiled to 1,089
    multiplications for its 879 and twice the stack traffic (docs/performance.md, "Null
    tests in the forward-dynamics stage"). For a function called only inside the generated C
    with every argument a work array or CasADi's zeros (checked here on every call: the caller
    set each slot of ``arg1`` to something other than 0), ``arg[k][i]`` reads the same
    numbers. A name whose function is not in ``code`` is skipped; a function with a caller
    that might pass 0, or none at all (an exported function), raises RuntimeError.
    """
    for name in names:
        found = _defined(code, name)
        if found is None:
            continue
        cname, start, end = found
        if _check_calls(code, cname, _inputs(code, name)) == 0:
            raise RuntimeError(f"derive/cinline.py: {name} is not called inside the generated C")
        code = code[:start] + READ.sub(r"arg[\1][\2]", code[start:end]) + code[end:]
    return code


WRITE = re.compile(r"if \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=)")


def _exported(code: str, name: str, cname: str) -> tuple[int, int]:
    """(start, end) of the exported wrapper CasADi printed for ``name``, which calls ``cname``."""
    head = (f"CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, "
            "casadi_int* iw, casadi_real* w, int mem){\n")
    start = code.find(head)
    body = f"  return {cname}(arg, res, iw, w, mem);\n}}\n"
    if start < 0 or not code.startswith(body, start + len(head)):
        raise RuntimeError(f"derive/cinline.py: {name}'s exported wrapper is not CasADi's known one")
    return start, start + len(head) + len(body)


def nulls_at_entry(code: str, sizes: dict) -> str:
    """``code`` with each exported SX function of ``sizes`` (name -> (nnz of each input, nnz of
    each output)) resolving CasADi's null arguments once, at its entry.

    CasADi's C tests every input read (``arg[k]? arg[k][i] : 0``: a null input is zeros) and
    every output write (``if (res[k]!=0) res[k][i]=...``: a null output is not wanted). In a
    law's long straight-line step that is a branch for each of a few hundred reads and
    writes, and GCC duplicates the code between them (as in the forward-dynamics stage,
    :func:`trust_args`). Here the body reads and writes without the tests, and the exported
    function, the one entry, first points each null input at zeros (``static const``) and
    each null output at a scratch array on its stack: the same numbers reach every caller's
    outputs, and a null output is still left alone. A name whose function is not in ``code``,
    or that the generated C calls from inside as well (its caller may pass 0), is left as it
    is; a body that calls another function or reads or writes in another form raises
    RuntimeError.
    """
    for name, (nnz_in, nnz_out) in sizes.items():
        found = _defined(code, name)
        if found is None:
            continue
        cname, start, end = found
        if code.count(f"{cname}(") != 2:  # called inside as well: the caller may pass 0
            continue
        body = WRITE.sub(r"\2", READ.sub(r"arg[\1][\2]", code[start:end]))
        if re.search(r"arg\[\d+\]\?|res\[\d+\]!=0|casadi_f\d+\(", body.split("{", 1)[1]):
            raise RuntimeError(f"derive/cinline.py: {name} is not a straight-line SX function")
        code = code[:start] + body + code[end:]
        w0, w1 = _exported(code, name, cname)
        entry = (f"CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, "
                 "casadi_int* iw, casadi_real* w, int mem){\n"
                 f"  /* null inputs read as zeros, null outputs written to a scratch array, here once */\n"
                 f"  static const casadi_real zero[{max(nnz_in, default=0) or 1}] = {{0}};\n"
                 f"  casadi_real unused[{max(nnz_out, default=0) or 1}];\n"
                 f"  const casadi_real* a[{len(nnz_in) or 1}];\n"
                 f"  casadi_real* r[{len(nnz_out) or 1}];\n"
                 "  int k;\n"
                 f"  for (k = 0; k < {len(nnz_in)}; ++k) a[k] = arg[k] ? arg[k] : zero;\n"
                 f"  for (k = 0; k < {len(nnz_out)}; ++k) r[k] = res[k] ? res[k] : unused;\n"
                 f"  return {cname}(a, r, iw, w, mem);\n}}\n")
        code = code[:w0] + entry + code[w1:]
    return code
