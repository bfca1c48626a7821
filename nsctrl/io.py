"""Atomic output files: every file is written to a temporary name in its
directory and renamed into place, so an interrupted run never leaves a
truncated .npz, .csv, .json or figure behind; a long run's temporary chunks live in a
:func:`scratch_dir` removed on the way out. Arrays too large for memory are written
block by block (:class:`Streamed`, :func:`write_csv_blocks`)."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .workers import HeldSignals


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
        # Ctrl-C / SIGTERM held back while the file is made and its name kept: between the
        # two, its handler's KeyboardInterrupt would leave the file behind unnamed
        with HeldSignals():
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            os.close(fd)
        yield Path(tmp)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


class Streamed:
    """A float64 array of ``shape`` that :func:`write_npz` writes block by block: ``blocks()``
    yields its rows in order, in C-order arrays (so it is never in memory at once)."""

    def __init__(self, shape: tuple, blocks):
        self.shape, self.blocks = tuple(int(d) for d in shape), blocks


def write_npz(path, arrays: dict) -> None:
    """NumPy archive of named arrays (and scalars, or :class:`Streamed` arrays), readable by
    ``numpy.load``; uncompressed (ZIP_STORED: writing 300 MB costs about a second, zlib on
    float64 signals several times the simulation for a fraction saved).

    Byte-for-byte reproducible: the zip entries carry a fixed timestamp (unlike
    ``numpy.savez``, which stamps the current time), so two identical runs give
    identical files, whether an array was in memory or streamed.
    """
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with zf.open(info, "w", force_zip64=True) as fh:
                if isinstance(value, Streamed):
                    np.lib.format.write_array_header_1_0(fh, {
                        "descr": np.lib.format.dtype_to_descr(np.dtype(float)),
                        "fortran_order": False, "shape": value.shape})
                    for block in value.blocks():
                        fh.write(memoryview(np.ascontiguousarray(block, dtype=float)).cast("B"))
                else:
                    np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)


def csv_names(shapes: dict[str, tuple]) -> list[str]:
    """The CSV's column names for signals of these shapes after the first axis: ``v`` for a
    scalar signal, ``v1..vk`` for a vector of width k."""
    return [name if not tail else f"{name}{j + 1}"
            for name, tail in shapes.items() for j in range(tail[0] if tail else 1)]


def write_csv(path, columns: dict[str, np.ndarray]) -> None:
    """CSV with one column per scalar signal; a vector signal v of width k gives v1..vk."""
    cols = {name: np.asarray(arr, float) for name, arr in columns.items()}
    names = csv_names({name: arr.shape[1:] for name, arr in cols.items()})
    # the width from the shape, not -1: a run that ended before its first row has size 0
    write_csv_blocks(path, names, [np.column_stack(
        [a.reshape(len(a), int(np.prod(a.shape[1:]))) for a in cols.values()])])


def write_csv_blocks(path, names: list[str], blocks) -> None:
    """CSV of the header ``names`` and the rows of ``blocks`` (2-D arrays, one column per
    name, in order), every number as ``%.17g`` (round-trips a float64); one block in
    memory at a time."""
    with atomic_path(path) as tmp, open(tmp, "w") as fh:
        fh.write(",".join(names) + "\n")
        for block in blocks:  # the formatting costs ~1 us a number (Python's own float format)
            np.savetxt(fh, block, delimiter=",", fmt="%.17g")


def check_writable(directory) -> Path:
    """Make ``directory`` (and its parents) and check that a file can be made in it; a
    ValueError naming it and the reason otherwise (before anything runs or is written)."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe.", dir=directory)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"output directory {directory}: cannot write there "
                         f"({exc.strerror or exc})") from None
    return directory


@contextmanager
def scratch_dir(directory, name: str):
    """A new hidden directory ``.<name>.<random>`` in ``directory`` for the run's temporary
    files (e.g. a long run's chunks, :class:`nsctrl.recording.Store`), removed with its
    contents on leaving, KeyboardInterrupt included."""
    path = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=directory))
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)


def write_json(path, obj) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=False) + "\n")


def save_figure(fig, path) -> None:
    """Save a matplotlib figure (format from the suffix: .png or .pdf)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip("."), dpi=130, bbox_inches="tight")
