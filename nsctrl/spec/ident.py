"""The identity of a robot model: a content hash of its kinematic structure.

Everything generated for a robot (C, header, registry, manifest) and everything
built from it (the compiled library in the cache) is keyed by this id, never by
the joint count: two URDFs with the same joints, origins, axes and tip frame
share one library (their masses and inertias are runtime parameters), and any
change of kinematics is another model. No SymPy here: nsctrl computes the id of
a robot at run time to find its generated code.

The generator (the repository's ``derive/``, installed as :mod:`nsctrl.derive`) is
not imported: :func:`source_hash` only reads its files.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
from functools import lru_cache
from pathlib import Path

SPEC_DIR = Path(__file__).resolve().parent
# what generated/ is a function of (besides the chain and the pinned SymPy and CasADi): the
# generator's sources, and the reader of the chain it is given (this file, the URDF reader and
# its rotations)
DERIVE_SOURCES = ("chain.py", "spatial.py", "lagrangian.py", "rnea.py", "identities.py", "checks.py",
                  "codegen.py", "emit.py", "cparts.py", "controllers.py", "command.py", "limits.py",
                  "sx.py", "pipeline.py", "trigpoly.py", "products.py", "torque_loop.py", "cinline.py")
SPEC_SOURCES = ("ident.py", "urdf.py", "rotations.py")


def derive_dir() -> Path:
    """The generator's directory (``derive/`` of the repository, ``nsctrl/derive`` of a wheel),
    found without importing it."""
    found = importlib.util.find_spec("nsctrl.derive")
    if found is None or not found.submodule_search_locations:
        raise ImportError("the generator nsctrl.derive is not installed with nsctrl")
    return Path(list(found.submodule_search_locations)[0])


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
    """The structure of a URDF chain (:class:`nsctrl.spec.urdf.Chain`): joint kinds, origins, axes,
    tip frame, exact (see ``Chain.structure``)."""
    return {"family": "urdf", "n": chain.n, **chain.structure()}


@lru_cache(maxsize=None)
def source_hash() -> str:
    """SHA-256 of the derive sources and of the chain reader (what generated code is a
    function of)."""
    h = hashlib.sha256()
    for folder, names in ((derive_dir(), DERIVE_SOURCES), (SPEC_DIR, SPEC_SOURCES)):
        for name in names:
            h.update(name.encode())
            h.update((folder / name).read_bytes())
    return h.hexdigest()
