"""Atomic output files: every file is written to a temporary name in its
directory and renamed into place, so an interrupted run never leaves a
truncated .npz, .csv, .json or figure behind."""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np


def _file_mode() -> int:
    """Permissions of a new file under the process umask (mkstemp's are always 0600)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


@contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path ``.<name>.<random>.tmp`` next to ``path``; rename it to
    ``path`` on success only (the temporary file is removed on any exception,
    KeyboardInterrupt included). The result gets the permissions of a file made by
    ``open`` under the umask."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        yield Path(tmp)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def write_npz(path, arrays: dict) -> None:
    """NumPy archive of named arrays (and scalars), readable by ``numpy.load``.

    Byte-for-byte reproducible: the zip entries carry a fixed timestamp (unlike
    ``numpy.savez``, which stamps the current time), so two identical runs give
    identical files.
    """
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)


def write_csv(path, columns: dict[str, np.ndarray]) -> None:
    """CSV with one column per scalar signal; a vector signal v of width k gives v1..vk."""
    names, cols = [], []
    for name, arr in columns.items():
        arr = np.asarray(arr, float)
        if arr.ndim == 1:
            names.append(name)
            cols.append(arr)
        else:
            for j in range(arr.shape[1]):
                names.append(f"{name}{j + 1}")
                cols.append(arr[:, j])
    with atomic_path(path) as tmp:
        np.savetxt(tmp, np.column_stack(cols), delimiter=",", header=",".join(names), comments="",
                   fmt="%.17g")


def write_json(path, obj) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=False) + "\n")


def save_figure(fig, path) -> None:
    """Save a matplotlib figure (format from the suffix: .png or .pdf)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip("."), dpi=130, bbox_inches="tight")
