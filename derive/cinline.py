"""CasADi's fmin/fmax helpers in the generated C, made inline comparisons.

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
