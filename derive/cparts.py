"""The generated C of one model in parts: translation units compiled in parallel.

CasADi writes one C file: a preamble (prefix macros, helpers, sparsity patterns)
then one block per function, each opened by a ``/* <prefix>_<name>:(...)->(...) */``
comment (a dependency that is not itself exported, e.g. the RK4's ``qdd_stage``,
comes right before the function that calls it; an exported function another one calls,
e.g. the 7-joint arms' ``tpid_f`` in ``tpid_rk4``, is emitted once, as its own block).
:func:`split_blocks` cuts the code there, :func:`calls` finds which blocks call into
which (a block's functions are ``static``: a caller must be in the callee's part); :func:`guard` wraps each block in ``#if NSCTRL_IN_PART(k)`` so that the one
file compiles whole (no macro: every part, as before) or as part ``k`` alone
(``-DNSCTRL_PART=k`` with ``-DCASADI_CODEGEN_PREFIX -DCODEGEN_PREFIX=<unique>_``
so each part's copies of CasADi's helpers get their own names). The build
(:mod:`nsctrl.build`) compiles the parts concurrently, each at the optimisation
level the manifest gives it (``"parts"``), and links them.

:func:`plan` groups the functions into parts, a block and the blocks it calls always
together: the functions a simulation calls every period (the RK4 step, the
controllers' ``*_step``) at ``HOT_OPT``, balanced over ``HOT_PARTS`` parts; the laws'
``*_init`` (called once per run) at ``ONCE_OPT`` in ``ONCE_PARTS`` part; all others
(called per sample or from Python) at ``COLD_OPT``, balanced over ``COLD_PARTS``
parts, by their estimated compile time (lines ** ``COST_EXPONENT`` per block). :func:`guard` checks that every part defines each
function it calls.
"""

from __future__ import annotations

import re
from pathlib import Path

HOT_OPT, COLD_OPT, ONCE_OPT = "-O3", "-O1", "-O0"
HOT_PARTS, COLD_PARTS, ONCE_PARTS = 2, 4, 1
# a function's compile time grows faster than its lines (register allocation over its
# live values): parts are balanced by lines ** COST_EXPONENT (docs/performance.md)
COST_EXPONENT = 1.5
CONFIG = "/* Configuration this file was compiled with */"
GUARD = """
/* nsctrl: this file compiles whole, or as one part (-DNSCTRL_PART=k, see the manifest's "parts") */
#ifdef NSCTRL_PART
#define NSCTRL_IN_PART(k) ((k) == NSCTRL_PART)
#else
#define NSCTRL_IN_PART(k) 1
#endif
"""


def is_hot(name: str) -> bool:
    """Called every control period of a simulation: the plant's RK4 step, a controller's step."""
    return name == "rk4" or name.endswith("_step")


def is_once(name: str) -> bool:
    """Called once per run: a law's initialisation (its -O0 costs microseconds a run and
    saves about half of its compile time, docs/performance.md)."""
    return name.endswith("_init")


def kind(names: list[str]) -> str:
    """``"hot"`` if any of ``names`` is (:func:`is_hot`), ``"once"`` if all are
    (:func:`is_once`), else ``"cold"``: the class of a cluster of blocks."""
    if any(is_hot(nm) for nm in names):
        return "hot"
    return "once" if all(is_once(nm) for nm in names) else "cold"


def split_blocks(code: str, prefix: str, names: list[str]) -> tuple[str, str, str, list[tuple[str, str]]]:
    """Cut CasADi's C into (preamble, configuration, sparsity, [(function name, block)]).

    ``names``: the short names of the exported functions; a block of any other name (a
    dependency) is joined to the block after it. ``configuration`` holds the exported
    version/size queries (kept in part 0 only).
    """
    head = re.compile(rf"^/\* {re.escape(prefix)}_(\w+):\(", re.M)
    starts = [(m.start(), m[1]) for m in head.finditer(code)]
    if not starts or CONFIG not in code[:starts[0][0]]:
        raise ValueError(f"unexpected CasADi output for {prefix}: no function blocks or no "
                         f"{CONFIG!r} section")
    pre = code[:starts[0][0]]
    i = pre.index(CONFIG)
    j = pre.index("static const casadi_int", i)
    blocks, pending = [], ""
    for (a, name), (b, _) in zip(starts, [*starts[1:], (len(code), "")]):
        if name in names:
            blocks.append((name, pending + code[a:b]))
            pending = ""
        else:
            pending += code[a:b]
    if pending or sorted(n for n, _ in blocks) != sorted(names):
        raise ValueError(f"unexpected CasADi output for {prefix}: blocks {[n for n, _ in blocks]} "
                         f"do not match the functions {names}")
    return pre[:i], pre[i:j], pre[j:], blocks


STATIC_DEF = re.compile(r"^static int (casadi_f\d+)\(", re.M)
CALL = re.compile(r"\b(casadi_f\d+)\(")


def calls(blocks: list[tuple[str, str]]) -> dict[str, set[str]]:
    """For each block, the other blocks whose (``static``) CasADi functions it calls.

    Raises ValueError if a block calls a CasADi function no block defines.
    """
    owner = {f: name for name, text in blocks for f in STATIC_DEF.findall(text)}
    out = {}
    for name, text in blocks:
        called = set(CALL.findall(text)) - set(STATIC_DEF.findall(text))
        unknown = sorted(called - owner.keys())
        if unknown:
            raise ValueError(f"the block of {name} calls {unknown}, which no block defines")
        out[name] = {owner[f] for f in called}
    return out


def clusters(blocks: list[tuple[str, str]], callees: dict | None = None) -> list[list[int]]:
    """The blocks (indices, in order) joined by calls either way: each cluster goes whole
    into one part. ``callees``: :func:`calls` of ``blocks`` if already known."""
    index = {name: k for k, (name, _) in enumerate(blocks)}
    root = list(range(len(blocks)))

    def find(k):
        while root[k] != k:
            root[k] = root[root[k]]
            k = root[k]
        return k

    for name, called in (callees if callees is not None else calls(blocks)).items():
        for callee in called:
            root[find(index[callee])] = find(index[name])
    groups: dict[int, list[int]] = {}
    for k in range(len(blocks)):
        groups.setdefault(find(k), []).append(k)
    return list(groups.values())


def plan(blocks: list[tuple[str, str]], callees: dict | None = None) -> list[dict]:
    """Parts of the functions: [{"opt": flag, "functions": [names], "lines": lines}], balanced
    by the estimated compile time (each block's lines ** COST_EXPONENT); a cluster
    (:func:`clusters`) is of the class :func:`kind` gives its functions. ``callees``:
    :func:`calls` of ``blocks`` if already known (the regular expressions over the whole
    C are most of the time of this step)."""
    parts = []
    lines = [text.count("\n") for _, text in blocks]
    groups = clusters(blocks, callees)
    for cls, opt, count in (("hot", HOT_OPT, HOT_PARTS), ("cold", COLD_OPT, COLD_PARTS),
                            ("once", ONCE_OPT, ONCE_PARTS)):
        mine = sorted(((sum(lines[k] ** COST_EXPONENT for k in ks), ks) for ks in groups
                       if kind([blocks[k][0] for k in ks]) == cls), reverse=True)
        bins = [[0.0, []] for _ in range(min(count, len(mine)))]
        for cost, ks in mine:  # costliest first into the lightest part
            b = min(bins, key=lambda x: x[0])
            b[0] += cost
            b[1] += ks
        parts += [{"opt": opt, "functions": [blocks[k][0] for k in sorted(b[1])],
                   "lines": sum(lines[k] for k in b[1])} for b in bins]
    return parts


def check_parts(blocks: list[tuple[str, str]], parts: list[dict], callees: dict | None = None) -> None:
    """Raise ValueError unless every function is in one part with every block it calls
    (``callees``: :func:`calls` of ``blocks`` if already known)."""
    part_of = {name: k for k, part in enumerate(parts) for name in part["functions"]}
    if sorted(part_of) != sorted(name for name, _ in blocks) or len(part_of) != len(blocks):
        raise ValueError(f"the parts {parts} do not hold each function once")
    for name, called in (callees if callees is not None else calls(blocks)).items():
        for callee in called:
            if part_of[callee] != part_of[name]:
                raise ValueError(f"{name} (part {part_of[name]}) calls {callee} "
                                 f"(part {part_of[callee]}): they must be in one part")


def guard(code: str, prefix: str, names: list[str]) -> tuple[str, list[dict]]:
    """The C with each function block guarded by its part, and the parts."""
    pre, config, sparsity, blocks = split_blocks(code, prefix, names)
    callees = calls(blocks)
    parts = plan(blocks, callees)
    check_parts(blocks, parts, callees)
    part_of = {name: k for k, part in enumerate(parts) for name in part["functions"]}
    out = [pre, GUARD, "\n#if NSCTRL_IN_PART(0)\n", config, "#endif\n\n", sparsity]
    for name, text in blocks:
        out += [f"#if NSCTRL_IN_PART({part_of[name]})\n", text, "#endif\n\n"]
    return "".join(out), parts


def header(cg, outdir: Path, prefix: str) -> str:
    """The C header CasADi's code generator ``cg`` writes (through a temporary folder)."""
    tmp = outdir / f".{prefix}_tmp"
    tmp.mkdir(exist_ok=True)
    cg.generate(str(tmp) + "/")
    text = (tmp / f"{prefix}.h").read_text()
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    return text


def registry(prefix: str, names: list[str]) -> str:
    """The registry ``<prefix>_registry.c``: the table of the generated functions
    (``nsctrl/csrc/nsctrl_registry.h``) the Python loader reads."""
    reg = [f'#include "{prefix}.h"\n', '#include "nsctrl_registry.h"\n\n',
           f"const nsctrl_entry {prefix}_registry[] = {{\n"]
    for nm in names:
        short = nm[len(prefix) + 1:]
        reg.append(f'  {{"{short}", {nm}, {nm}_work, {nm}_n_in, {nm}_n_out, {nm}_name_in, '
                   f'{nm}_name_out, {nm}_sparsity_in, {nm}_sparsity_out}},\n')
    reg.append("  {0, 0, 0, 0, 0, 0, 0, 0, 0}\n};\n")
    return "".join(reg)


__all__ = ["calls", "check_parts", "clusters", "guard", "header", "is_hot", "is_once", "kind", "plan", "registry",
           "split_blocks"]
