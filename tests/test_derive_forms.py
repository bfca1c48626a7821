"""The derivation's cheaper forms for a new URDF's first use (issue 19, docs/performance.md):
the SymPy -> SX memo keyed by structure, dgdq as CasADi's Hessian of U, the torque loop's
cross term without S and Rdot, the checks' kinetic energy by forward AD, a URDF chain's S, Rdot
and Jdot by CasADi.

derive/codegen.py (``SympyToSX.key``, ``dgdq``, ``velocity_terms``), derive/torque_loop.py (``cross``),
derive/checks.py (``kinetic_energy_sx``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from sympy.core.cache import clear_cache

import nsctrl
from nsctrl.derive import checks, cparts
from nsctrl.derive.chain import PlanarChain
from nsctrl.derive.codegen import Generator, SympyToSX
from nsctrl.derive.lagrangian import kinetic_energy_sum, model_from
from nsctrl.derive.pipeline import chain_for, symbolic_model
from nsctrl.spec.urdf_robot import urdf_spec
from urdf_gen import random_chain_urdf


def test_the_memo_key_is_equality():
    """Two equal expressions built apart (distinct objects) get one key and one SX; unequal
    ones, including a Float against an Integer inside a product (Basic.__eq__ tells them
    apart there), get different keys."""
    x, y = sp.symbols("x y")
    a = sp.Mul(sp.Add(x, y, evaluate=False), sp.sin(x), evaluate=False)
    clear_cache()  # else SymPy's cache hands back the same objects
    b = sp.Mul(sp.Add(x, y, evaluate=False), sp.sin(x), evaluate=False)
    assert a.args[0] is not b.args[0]
    assert a == b and a is not b
    sx = SympyToSX({x: ca.SX.sym("x"), y: ca.SX.sym("y")})
    assert sx.key(a) == sx.key(b)
    assert sx(a) is sx(b)  # the second translation is the memo's hit
    assert sx.key(sp.Mul(2, x)) != sx.key(sp.Mul(sp.Float(2.0), x))
    assert (sp.Mul(2, x) == sp.Mul(sp.Float(2.0), x)) is False
    assert sx.key(sp.cos(x)) != sx.key(sp.sin(x)) != sx.key(sp.sin(y))
    assert sx.key(("sincos", x + y)) == sx.key(("sincos", sp.Add(y, x)))


@pytest.mark.parametrize("robot", ["panda", "paper"])
def test_dgdq_is_the_symmetric_derivative_of_g(robot):
    """dgdq (the Hessian of U by CasADi) against central differences of the generated g, at
    seeded random q: agreement to 1e-6 of max|dgdq| + 1 (step 1e-5 rad: truncation
    ~1e-10 |g'''|, rounding ~1e-16 |g| / 1e-5 ~ 1e-9 here); symmetric to 1e-12 of the scale
    (rounding of one expression, a Hessian is symmetric by construction)."""
    r = nsctrl.Robot.panda() if robot == "panda" else nsctrl.Robot.paper()
    rng, h = np.random.default_rng(5), 1e-5
    for _ in range(4):
        q = rng.uniform(-1.5, 1.5, r.n)
        D = np.asarray(r.dgdq(q))
        fd = np.column_stack([(np.asarray(r.g(q + h * e)) - np.asarray(r.g(q - h * e))).ravel() / (2 * h)
                              for e in np.eye(r.n)])
        scale = np.max(np.abs(D)) + 1
        assert np.max(np.abs(D - fd)) <= 1e-6 * scale
        assert np.max(np.abs(D - D.T)) <= 1e-12 * scale


@pytest.mark.parametrize("robot", ["panda", "paper"])
def test_the_cross_term_is_the_one_of_S_and_Rdot(robot):
    """tpid_out's cross term, now alpha e^T (h - g - Rdot dq), against alpha e^T (-Rdot/2 + S)
    dq from the model's own S and Rdot (SymPy-derived, generated apart), at seeded random
    states: to 1e-10 of alpha |e| (|Rdot| + |S|) |dq| (two formulations of one number,
    each rounded over a few hundred operations)."""
    r = nsctrl.Robot.panda() if robot == "panda" else nsctrl.Robot.paper()
    lib, n = r.lib, r.n
    rng = np.random.default_rng(23)
    for _ in range(5):
        z, q, dq = rng.normal(size=n), rng.uniform(-1.5, 1.5, n), rng.normal(size=n) * 2
        alpha = rng.uniform(0.1, 2)
        c = lib.pack("tpid", "c", {"q_cmd": q + rng.normal(size=n), "K_P": np.full(n, 50.0),
                                   "K_I": np.full(n, 5.0), "K_D": np.full(n, 8.0), "alpha": alpha,
                                   "q_lower": np.full(n, -10.0), "q_upper": np.full(n, 10.0),
                                   "limit_margin": np.full(n, 0.1), "K_L": np.zeros(n)})
        y = np.asarray(lib.function("tpid_out", r.p, c)(np.concatenate([z, q, dq]))).ravel()
        cross = lib.unpack("tpid", "y", y[None])["cross"][0]
        e = c[:n] - q
        S, Rdot = np.asarray(r.S(q, dq)), np.asarray(r.Rdot(q, dq))
        want = alpha * e @ (-Rdot / 2 + S) @ dq
        scale = alpha * np.linalg.norm(e) * (np.linalg.norm(Rdot) + np.linalg.norm(S)) * np.linalg.norm(dq)
        assert abs(cross - want) <= 1e-10 * scale


def test_the_checks_kinetic_energy_is_the_sympy_sum(tmp_path):
    """The checks' kinetic energy (forward AD of the centres of mass) equals the SymPy sum
    of derive/lagrangian.py (its Jacobians) on a seeded random 4-joint chain, at seeded
    states and parameters: to 1e-12 of T + 1 (one sum, two orders of rounding)."""
    rng = np.random.default_rng(11)
    (tmp_path / "random4.urdf").write_text(random_chain_urdf(rng, 4))
    chain = chain_for(urdf_spec(tmp_path / "random4.urdf", tip="tip").kinematics())
    assert not isinstance(chain, PlanarChain)
    gen = Generator(symbolic_model(chain), "t")
    T_ad = checks.kinetic_energy_sx(gen)
    T_sp = gen.sx(kinetic_energy_sum(chain))
    f = ca.Function("T", [gen.q, gen.dq, gen.p], [T_ad, T_sp])
    for _ in range(4):
        p = np.concatenate([chain.sample_params(rng), np.zeros(gen.p.shape[0] - len(chain.params))])
        a, b = (float(v) for v in f(rng.uniform(-3, 3, gen.n), rng.normal(size=gen.n) * 2, p))
        assert abs(a - b) <= 1e-12 * (abs(b) + 1)


def test_the_laws_inits_are_compiled_at_O0_alone():
    """A law's ``*_init`` (once a run) goes to the ``ONCE_OPT`` part; a cluster with an init
    and a function called per sample stays cold, one with a step is hot."""
    blocks = [("pid_x_init", "static int casadi_f0(void) {\n}\n"),
              ("nso_x_init", "static int casadi_f1(void) {\n}\n"),
              ("pid_x_step", "static int casadi_f2(void) {\n}\n"),
              ("S", "static int casadi_f3(void) {\n}\n"),
              ("nso_y_init", "static int casadi_f4(void) {\n  if (casadi_f3()) return 1;\n}\n")]
    parts = cparts.plan(blocks)
    by_opt = {p["opt"]: sorted(p["functions"]) for p in parts}
    assert len(parts) == 3 and by_opt == {cparts.HOT_OPT: ["pid_x_step"],
                                          cparts.COLD_OPT: ["S", "nso_y_init"],
                                          cparts.ONCE_OPT: ["nso_x_init", "pid_x_init"]}
    assert cparts.ONCE_OPT == "-O0" and cparts.kind(["pid_x_init", "pid_x_step"]) == "hot"
    cparts.check_parts(blocks, parts)


def test_a_urdf_chains_S_Rdot_Jdot_are_the_sympy_ones(tmp_path):
    """S = (N - N^T)/2, Rdot and Jdot by CasADi (Generator.velocity_terms) against the SymPy
    Christoffel S, Rdot and Jdot of derive/lagrangian.py (``velocity_terms=True``) on a
    seeded random 4-joint chain at seeded states: to 1e-12 of the largest entry + 1 (the
    same exact derivatives, rounded in two orders)."""
    rng = np.random.default_rng(12)
    (tmp_path / "random4.urdf").write_text(random_chain_urdf(rng, 4))
    chain = chain_for(urdf_spec(tmp_path / "random4.urdf", tip="tip").kinematics())
    model = symbolic_model(chain)
    assert model.S is None and model.Rdot is None and model.Jdot is None
    full = model_from(chain, model.T, model.R, model.U, h=model.h)  # with SymPy's derivatives
    gen = Generator(model, "t")
    gen.R, gen.J = gen.sx(model.R), gen.sx(model.J)
    ours = gen.velocity_terms()
    theirs = [gen.sx(m) for m in (full.S, full.Rdot, full.Jdot)]
    f = ca.Function("v", [gen.q, gen.dq, gen.p], [*ours, *theirs])
    for _ in range(4):
        p = np.concatenate([chain.sample_params(rng), np.zeros(gen.p.shape[0] - len(chain.params))])
        out = [np.array(v) for v in f(rng.uniform(-3, 3, gen.n), rng.normal(size=gen.n) * 2, p)]
        for a, b in zip(out[:3], out[3:]):
            assert np.max(np.abs(a - b)) <= 1e-12 * (np.max(np.abs(b)) + 1)
        assert np.max(np.abs(out[0] + out[0].T)) == 0.0  # skew by construction
