"""Case files: a Run's HDF5 file with the ``sweep_case`` record and a checksum of its data.

The worker seals the file it built: ``sweep_data_sha256`` is the sha256 over every dataset
(path, dtype, shape and values, in path order) and the ``sweep_case`` record, and
``sweep_case_version`` says which format the record follows (plan.CASE_FORMAT_VERSION).
A resumed sweep trusts a case file only when it opens, its record names the case, and its
data hash as sealed: a damaged file of the same size or an overwritten dataset is computed
again. Files of format 1 carry no checksum and are computed again too.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ..errors import ResultFileError
from .plan import CASE_FORMAT_VERSION

CHECKSUM_ATTR = "sweep_data_sha256"
VERSION_ATTR = "sweep_case_version"


def data_sha256(f) -> str:
    """sha256 over the datasets of an open h5py File (strings as UTF-8, numbers as their
    little-endian bytes) and its sweep_case record."""
    import h5py
    names: list[str] = []
    f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset)
                 else None)
    return arrays_sha256({name: f[name][()] for name in names}, f.attrs.get("sweep_case", ""))


def arrays_sha256(datasets: dict, record) -> str:
    """data_sha256 of a file with these datasets (path: values as h5py reads them back;
    str where it gives UTF-8 bytes) and sweep_case attribute ``record``."""
    digest = hashlib.sha256()
    for name in sorted(datasets):
        array = np.asarray(datasets[name])
        digest.update(f"{name}\0{array.dtype.str}\0{array.shape}\0".encode())
        if array.dtype.kind == "O":
            for item in array.ravel():
                digest.update(item if isinstance(item, bytes) else str(item).encode())
                digest.update(b"\0")
        else:
            digest.update(np.ascontiguousarray(array, dtype=array.dtype.newbyteorder("<"))
                          .tobytes())
    digest.update(str(record).encode())
    return digest.hexdigest()


def seal(path: Path) -> None:
    """Add the checksum and the record's format version to the case file at ``path``."""
    import h5py
    with h5py.File(path, "r+") as f:
        f.attrs[VERSION_ATTR] = CASE_FORMAT_VERSION
        f.attrs[CHECKSUM_ATTR] = data_sha256(f)


def seal_written(f, written: dict) -> None:
    """seal() on the open h5py File ``f`` being built, from ``written`` (results.run_image:
    the values of every dataset it wrote), without reading the datasets back."""
    f.attrs[VERSION_ATTR] = CASE_FORMAT_VERSION
    f.attrs[CHECKSUM_ATTR] = arrays_sha256(written, f.attrs.get("sweep_case", ""))


def read_case_meta(path: Path, verify: bool = False) -> dict:
    """The ``sweep_case`` record stored in a case file's attributes; with ``verify`` the
    file's data must also hash as sealed (ResultFileError otherwise)."""
    import h5py
    from ..results import FORMAT
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise ResultFileError(f"{path}: not an engine_model result file")
            text = f.attrs.get("sweep_case")
            if text is not None and verify:
                sealed = f.attrs.get(CHECKSUM_ATTR)
                if sealed is None:
                    raise ResultFileError(f"{path}: case file without a checksum (made by an "
                                          f"older engine_model)")
                if data_sha256(f) != sealed:
                    raise ResultFileError(f"{path}: damaged (its data no longer match its "
                                          f"checksum)")
    except ResultFileError:
        raise
    except Exception:       # h5py raises OSError, KeyError, ValueError ... on damaged files
        raise ResultFileError(f"{path}: not an HDF5 file, truncated or damaged") from None
    if text is None:
        raise ResultFileError(f"{path}: not a sweep case file (no sweep_case attribute)")
    try:
        return json.loads(text)
    except ValueError:
        raise ResultFileError(f"{path}: damaged sweep_case attribute") from None
