"""Layouts of the generated vectors: named blocks, packed and unpacked.

A layout is the manifest's ``[(block name, size), ...]`` of one vector (p, c, s, y, d, x)
in vector order (docs/controller.md, "Layouts"); :class:`nsctrl.library.Library` reads
the layouts from the manifest, these functions apply one.
"""

from __future__ import annotations

import numpy as np

Layout = list  # [(block name, size), ...] in vector order


def unpack(vector: np.ndarray, layout) -> dict[str, np.ndarray]:
    """Split a generated vector (or the last axis of an array of them) into named blocks.

    Parameters
    ----------
    vector : ndarray, (..., size)
        Its last axis has the layout's total size.
    layout : list of (str, int)
        Block names and sizes in order (from the manifest).

    Returns
    -------
    dict of str to ndarray
        Views of ``vector``, one per block, shape (..., block size).
    """
    out, k = {}, 0
    for name, size in layout:
        out[name] = vector[..., k:k + size]
        k += size
    return out


def pack(values: dict, layout) -> np.ndarray:
    """Inverse of :func:`unpack`: a float vector from named blocks.

    Parameters
    ----------
    values : dict of str to array_like
        One entry per block of ``layout`` (more entries are ignored).
    layout : list of (str, int)

    Raises
    ------
    ValueError
        If a block is missing or has the wrong number of entries (names the block).
    """
    parts = []
    for name, size in layout:
        if name not in values:
            raise ValueError(f"{name}: missing (the layout needs blocks "
                             f"{', '.join(b for b, _ in layout)})")
        v = np.asarray(values[name], float).reshape(-1)
        if v.size != size:
            raise ValueError(f"{name}: expected {size} entries, got {v.size}")
        parts.append(v)
    return np.concatenate(parts)


def size(layout) -> int:
    """Total number of entries of a layout.

    Parameters
    ----------
    layout : list of (str, int)
    """
    return sum(s for _, s in layout)


def offset(layout, name: str) -> int:
    """Offset of a block in a vector with this layout.

    Parameters
    ----------
    layout : list of (str, int)
    name : str
        The block.

    Raises
    ------
    KeyError
        Naming the block if the layout has none of that name.
    """
    k = 0
    for block, s in layout:
        if block == name:
            return k
        k += s
    raise KeyError(f"no block {name!r} in the layout ({', '.join(b for b, _ in layout)})")
