"""The limit potential U_L (nsctrl.null.potential, derive/limits.py): values, gradient,
C^1 at the margins, the generated expressions equal to the numpy ones, bad input."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from nsctrl.derive import limits as dl
from nsctrl.spec import ConfigError, scenario_from_dict
from nsctrl.null import potential as pot

LO, HI = np.array([-2.9, -1.76, -3.07, -0.5]), np.array([2.9, 1.76, -0.07, 3.75])
DELTA, K_L = np.array([0.3, 0.2, 0.4, 0.25]), np.array([500.0, 2000.0, 50.0, 1.0])


def _random_q(rng, k=200):
    return rng.uniform(LO - 0.2, HI + 0.2, size=(k, 4))


def test_zero_outside_the_margins():
    rng = np.random.default_rng(0)
    q = rng.uniform(LO + DELTA, HI - DELTA, size=(500, 4))
    assert np.all(pot.potential(q, LO, HI, DELTA, K_L) == 0.0)
    g = pot.gradient(q, LO, HI, DELTA, K_L)
    assert np.all(g == 0.0) and not np.signbit(g).any()  # an exact +0.0 (bit for bit laws)


def test_gradient_against_finite_differences():
    rng = np.random.default_rng(1)
    h = 1e-6
    for q in _random_q(rng):
        g = pot.gradient(q, LO, HI, DELTA, K_L)
        fd = np.array([(pot.potential(q + h * e, LO, HI, DELTA, K_L)
                        - pot.potential(q - h * e, LO, HI, DELTA, K_L)) / (2 * h) for e in np.eye(4)])
        # U_L is piecewise quadratic: central differences are exact up to rounding
        # (K_L * 1e-6 rad * 1e-16 / 1e-6) except within h of a margin, where the kink of
        # the gradient gives an error of at most K_L h / 2
        assert np.abs(fd - g).max() <= K_L.max() * h


def test_C1_at_the_margins():
    """U_L and dU_L/dq are continuous at q = q_lower + delta and q_upper - delta; the
    Hessian jumps from 0 to K_L there."""
    for side, edge in (("lower", LO + DELTA), ("upper", HI - DELTA)):
        for eps in (1e-4, 1e-7, 1e-10):
            inside = edge + (eps if side == "upper" else -eps)
            outside = edge - (eps if side == "upper" else -eps)
            gi = pot.gradient(inside, LO, HI, DELTA, K_L)
            go = pot.gradient(outside, LO, HI, DELTA, K_L)
            assert np.all(go == 0.0)
            # the gradient inside is K_L times the penetration eps (up to the rounding of edge)
            assert np.allclose(np.abs(gi), K_L * eps, rtol=1e-4, atol=K_L * 1e-15)
            assert pot.potential(inside, LO, HI, DELTA, K_L) <= K_L.sum() * eps**2
            assert np.all(pot.hessian_diagonal(inside, LO, HI, DELTA, K_L) == K_L)
            assert np.all(pot.hessian_diagonal(outside, LO, HI, DELTA, K_L) == 0.0)


def test_generated_expressions_equal_the_numpy_ones():
    """derive/limits.py (what the C evaluates) against nsctrl.null.potential, and the
    CasADi AD gradient of U_L against the closed-form gradient."""
    q = ca.SX.sym("q", 4)
    C = {k: ca.DM(v) for k, v in (("q_lower", LO), ("q_upper", HI), ("limit_margin", DELTA), ("K_L", K_L))}
    U = dl.potential(q, C)
    f = ca.Function("f", [q], [U, dl.gradient(q, C), ca.gradient(U, q)])
    rng = np.random.default_rng(2)
    for x in _random_q(rng, 100):
        u, g, g_ad = (np.array(v).ravel() for v in f(x))
        assert u[0] == pytest.approx(float(pot.potential(x, LO, HI, DELTA, K_L)), rel=1e-14, abs=1e-300)
        assert np.array_equal(g, pot.gradient(x, LO, HI, DELTA, K_L))
        assert np.allclose(g, g_ad, rtol=1e-14, atol=1e-12)  # rounding of the AD's 2 p / 2


def test_gate_freezes_every_integral_while_a_joint_is_inside():
    q = ca.SX.sym("q", 4)
    C = {k: ca.DM(v) for k, v in (("q_lower", LO), ("q_upper", HI), ("limit_margin", DELTA), ("K_L", K_L))}
    gate = ca.Function("g", [q], [dl.integrator_gate(q, C)])
    mid = (LO + HI) / 2
    assert float(gate(mid)) == 1.0
    for j, edge in ((0, LO + DELTA / 2), (3, HI - DELTA / 2)):
        x = mid.copy()
        x[j] = edge[j]
        assert float(gate(x)) == 0.0


def _panda_doc(**null):
    import tomllib
    from importlib.resources import files

    doc = tomllib.loads((files("nsctrl") / "scenarios" / "panda-pose.toml").read_text())
    doc["null"].update(null)
    return doc


@pytest.mark.parametrize("null, field, words", [
    ({"limit_margin": -0.1, "limit_gain": 100.0}, "null.limit_margin", "must be >= 0"),
    ({"limit_margin": float("nan"), "limit_gain": 100.0}, "null.limit_margin", "finite"),
    ({"limit_margin": float("inf"), "limit_gain": 100.0}, "null.limit_margin", "finite"),
    ({"limit_margin": 1.6, "limit_gain": 100.0}, "null.limit_margin", "half its range"),
    ({"limit_margin": 0.1, "limit_gain": -1.0}, "null.limit_gain", "must be >= 0"),
    ({"limit_margin": 0.1}, "null.limit_margin", "limit_gain"),
])
def test_bad_margins_and_gains_are_rejected(null, field, words):
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(_panda_doc(**null), "bad.toml")
    text = str(info.value)
    assert "bad.toml" in text and field in text and words in text and "\n" not in text


def test_bad_margin_exits_2_with_one_line(tmp_path, capsys):
    from nsctrl.sim import main

    from importlib.resources import files

    path = tmp_path / "bad.toml"
    body = (files("nsctrl") / "scenarios" / "panda-pose.toml").read_text()
    path.write_text(body.replace("blend_time = 5.0", "blend_time = 5.0\nlimit_margin = -0.1\nlimit_gain = 10.0"))
    assert main([str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.toml" in err[0] and "null.limit_margin" in err[0]
    assert not (tmp_path / "out").exists()


def test_margin_is_a_study_axis():
    """A study's dotted path null.limit_margin sets the field the scenario reader checks."""
    from nsctrl.study import fields

    doc = _panda_doc(limit_margin=0.1, limit_gain=100.0)
    fields.assign(doc, "null.limit_margin", 0.2)
    assert scenario_from_dict(doc, "s.toml").null.limit_margin == (0.2,) * 7
    fields.assign(doc, "null.limit_margin", 2.0)
    with pytest.raises(ConfigError, match="half its range"):
        scenario_from_dict(doc, "s.toml")
