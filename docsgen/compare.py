"""A committed block against a fresh one: the same words, numbers equal to their printed digits.

Tolerances (the reason for each):

* A number with a decimal point or an exponent (``3.2e-6``, ``4.76``, ``0.036``) may differ
  by one unit of its last printed digit: each side is the rounding of the run's value to
  those digits, half a unit each, so a value next to a rounding boundary may print one
  unit apart on another platform (libm and compiler differences reach the trajectories
  at ~1e-15 relative); any larger difference is a changed result.
* A number below 1e-11 (of m or rad: the observer's exact cancellation leaves errors at
  floating-point rounding, 1e-14 - 1e-13) is rounding noise whose digits depend on the
  platform: it is pinned to its order, the fresh value at most 10 times the printed one.
* An integer of two or more digits (``141`` N m, ``100`` %) is a measured value printed to
  its units: one unit apart. A one-digit integer is a label or a count (``joint 4``,
  ``t = 0``, ``2 %``) and must be equal.
"""

from __future__ import annotations

import re

NUMBER = re.compile(r"(?<![A-Za-z_\d.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")

#: Below this (m, rad) a number is rounding noise: pinned to its order (see the module).
ROUNDING = 1e-11


def unit(token: str) -> float:
    """One unit of the last printed digit of ``token``."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def number_ok(old: str, new: str) -> bool:
    """Whether the fresh ``new`` agrees with the committed ``old`` (module docstring)."""
    a, b = float(old), float(new)
    if abs(a) < ROUNDING and abs(b) < ROUNDING:
        return abs(b) <= 10 * max(abs(a), 1e-16)
    if "." not in old and "e" not in old.lower() and len(old.lstrip("+-")) == 1:
        return a == b
    return abs(a - b) <= unit(old) * (1 + 1e-9)


def differences(old: str, new: str) -> list[str]:
    """The disagreements of two block texts, one line each (empty: they agree)."""
    words_old, words_new = NUMBER.split(old), NUMBER.split(new)
    nums_old, nums_new = NUMBER.findall(old), NUMBER.findall(new)
    if [w.split() for w in words_old] != [w.split() for w in words_new]:
        lo, ln = old.strip().splitlines(), new.strip().splitlines()
        bad = [f"  committed: {a}\n  fresh:     {b}" for a, b in zip(lo, ln)
               if NUMBER.sub("#", a).split() != NUMBER.sub("#", b).split()]
        return bad or [f"  committed has {len(lo)} lines, fresh {len(ln)}"]
    out = []
    for line_old, line_new in zip(old.strip().splitlines(), new.strip().splitlines()):
        for a, b in zip(NUMBER.findall(line_old), NUMBER.findall(line_new)):
            if not number_ok(a, b):
                out.append(f"  {a} -> {b} in: {line_old.strip()[:100]}")
    assert len(nums_old) == len(nums_new)
    return out
