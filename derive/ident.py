"""The identity of a robot model: a content hash of its kinematic structure.

Everything generated for a robot (C, header, registry, manifest) and everything
built from it (the compiled library in the cache) is keyed by this id, never by
the joint count: two URDFs with the same joints, origins, axes and tip frame
share one library (their masses and inertias are runtime parameters), and any
change of kinematics is another model. No SymPy here: nsctrl computes the id of
a robot at run time to find its generated code.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from pathlib import Path

DERIVE_DIR = Path(__file__).resolve().parent
# what generated/ is a function of (besides the chain and the pinned SymPy and CasADi)
DERIVE_SOURCES = ("chain.py", "spatial.py", "lagrangian.py", "rnea.py", "identities.py", "checks.py",
                  "codegen.py", "cparts.py", "controllers.py", "sx.py", "pipeline.py", "ident.py",
                  "urdf.py")


def model_id(structure: dict) -> str:
    """``<family><n>_<12 hex digits of sha256>`` of the canonical JSON of ``structure``.

    ``structure`` holds at least ``family`` (``planar`` or ``urdf``) and ``n``.
    """
    text = json.dumps(structure, sort_keys=True, separators=(",", ":"))
    return f"{structure['family']}{structure['n']}_{hashlib.sha256(text.encode()).hexdigest()[:12]}"


def planar_structure(n: int) -> dict:
    """The structure of the planar n-link arm (lengths, centres, masses, inertias are parameters)."""
    return {"family": "planar", "n": n}


def urdf_structure(chain) -> dict:
    """The structure of a URDF chain (:class:`derive.urdf.Chain`): joint kinds, origins, axes,
    tip frame, exact (see ``Chain.structure``)."""
    return {"family": "urdf", "n": chain.n, **chain.structure()}


@lru_cache(maxsize=None)
def source_hash() -> str:
    """SHA-256 of the derive sources (what generated code is a function of)."""
    h = hashlib.sha256()
    for name in DERIVE_SOURCES:
        h.update(name.encode())
        h.update((DERIVE_DIR / name).read_bytes())
    return h.hexdigest()
