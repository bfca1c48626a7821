"""One path for every robot: chain -> symbolic model -> proofs and checks -> generated C.

:func:`generate_robot` is what ``make derive`` runs for each shipped robot and what
``nsctrl.Robot.from_urdf`` runs, into the cache, for a URDF it has not seen:

1. the symbolic model (:func:`symbolic_model`): for a planar arm the expanded
   Lagrangian of :mod:`derive.lagrangian` (its identities proven symbolically,
   :mod:`derive.identities`); for a URDF chain the recursions of
   :mod:`derive.spatial` (R by composite rigid bodies, h by Newton-Euler, g = dU/dq,
   C from the Christoffel symbols of R) kept as DAGs;
2. the CasADi functions of :class:`derive.codegen.Generator`, of :func:`generated_form`'s
   model (a planar arm's R and h by its recursions, once proven equal);
3. the numeric checks of :mod:`derive.checks` on those functions, including the
   agreement with the Lagrangian formulation; any failure stops;
4. the C, header, registry and manifest, named by the model id (:mod:`nsctrl.spec.ident`).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from sympy.core.parameters import distribute

from . import checks, codegen, emit, identities
from .chain import PlanarChain
from nsctrl.spec.ident import model_id
from .lagrangian import derive, model_from, potential_energy
from .products import matmul
from .spatial import SpatialChain


def symbolic_model(chain):
    """The model of (1)-(8) whose expressions become the C."""
    if isinstance(chain, PlanarChain):
        return derive(chain)
    with distribute(False):
        R = chain.inertia_matrix_crba()
        T = matmul(chain.dq.T, R, chain.dq)[0] / 2
        return model_from(chain, T, R, potential_energy(chain), h=chain.bias_torque(),
                          velocity_terms=False)


def generated_form(model):
    """The model whose R and h become the C: a URDF chain's as :func:`symbolic_model` gives it
    (its R and h are the recursions already); a planar arm's with its Lagrangian R and h
    replaced by the recursions, composite rigid bodies and Newton-Euler (:mod:`derive.rnea`),
    which :mod:`derive.identities` proves equal to them (``crba_residual``,
    ``rnea_residual``) before this is called. The same functions in fewer operations (planar
    7: R 1,121 -> 356 and h 4,097 -> 277 CasADi instructions); the plant's forward dynamics
    used them already. S, Rdot, C and Jdot stay the Lagrangian ones, proven."""
    if not isinstance(model.chain, PlanarChain):
        return model
    return dataclasses.replace(model, R=model.chain.inertia_matrix_crba(), h=model.chain.bias_torque())


def chain_for(kinematics):
    """The symbolic chain of a robot spec's ``kinematics()`` (nsctrl.spec.robot.RobotSpec): a
    planar arm gives its number of links, a URDF arm its chain (:class:`nsctrl.spec.urdf.Chain`)."""
    return PlanarChain(kinematics) if isinstance(kinematics, int) else SpatialChain(kinematics)


def generate_robot(chain, outdir: Path, *, log=None, on_code=None) -> dict:
    """Derive, prove/check and generate one robot into ``outdir``; return its manifest.

    ``log(message)`` is called at each step with the time it took (default: silent).
    ``on_code(model_id, outdir)``, if given, is called once the C, header, registry and a
    first manifest are written, before the numeric checks (a new URDF's first use starts
    compiling then, :func:`nsctrl.build.precompile_model`); the manifest is written again
    after them with what they checked. Without it the files are written only after the
    checks passed (``make derive``: nothing half-written).
    Raises :class:`~derive.identities.IdentityError` if an identity fails.
    """
    say = log or (lambda msg: None)
    t0 = time.perf_counter()
    model = symbolic_model(chain)
    t1 = time.perf_counter()
    say(f"symbolic model in {t1 - t0:.1f} s")
    proven = identities.check_all(model) if isinstance(chain, PlanarChain) else []
    t2 = time.perf_counter()
    if proven:
        say(f"{len(proven)} identities proven symbolically in {t2 - t1:.1f} s")
    gen = codegen.Generator(generated_form(model), model_id(chain.structure()))
    gen.model_functions()
    gen.controller_functions()
    t3 = time.perf_counter()
    say(f"CasADi functions in {t3 - t2:.1f} s")
    if on_code is None:
        checked = checks.check_numeric(gen)
        t4 = time.perf_counter()
        say(f"{len(checked)} identities checked numerically in {t4 - t3:.1f} s")
        manifest = emit.generate(gen, Path(outdir), proven + checked)
        say(f"C generated in {time.perf_counter() - t4:.1f} s")
        return manifest
    parts = emit.write_code(gen, Path(outdir))  # the C first: compiled while the checks run
    emit.write_manifest(gen, Path(outdir), parts, proven)
    t4 = time.perf_counter()
    say(f"C generated in {t4 - t3:.1f} s")
    on_code(gen.model_id, Path(outdir))
    checked = checks.check_numeric(gen)
    say(f"{len(checked)} identities checked numerically in {time.perf_counter() - t4:.1f} s")
    return emit.write_manifest(gen, Path(outdir), parts, proven + checked)


__all__ = ["chain_for", "generate_robot", "generated_form", "symbolic_model"]
