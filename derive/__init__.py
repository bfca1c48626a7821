"""Symbolic derivation of the chapter's model (SymPy) and C generation (CasADi).

Flow: :mod:`derive.chain` (kinematics of a serial chain) ->
:mod:`derive.lagrangian` (R, U, g, S, ... from the Lagrangian) ->
:mod:`derive.identities` (symbolic proofs of (2), (3), (22), (28), skew-symmetry) ->
:mod:`derive.codegen` (CasADi functions of the model and the controllers) ->
:mod:`derive.emit` (their C in parts, :mod:`derive.cparts`, header, registry, manifest).

Run ``python -m derive`` (``make derive``) to regenerate ``generated/``.
"""
