"""Binary traces: Parquet (pyarrow), MAT v5 (scipy.io), MAT v7.3 and HDF5 (h5py).

Only the columns asked for are read: a 1e7-row Parquet file with many
columns costs the memory of the two that are used. A column (a MAT variable,
an HDF5 dataset) must be a vector: shape (n,), (n, 1) or (1, n). Units come
from a bracket in the name (``x [mm]``, as in text headers), the Parquet field
metadata key ``unit`` or an HDF5 attribute ``unit``/``units``.

Experiments: an HDF5 or MAT v7.3 file whose root holds the columns is one
experiment; otherwise every group that holds them is one (in file order).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from feeddrive.exceptions import DataError
from feeddrive.io._table import Table
from feeddrive.io.units import split_header

__all__ = ["read_parquet", "read_mat5", "read_hdf5"]


def _vector(path: Path, name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim == 0 or (arr.ndim == 2 and 1 not in arr.shape) or arr.ndim > 2:
        raise DataError(f"{path}: {name!r} has shape {arr.shape}, not a vector of samples")
    return arr.reshape(-1)


def _named(
    path: Path, headers: list[str]
) -> tuple[tuple[str, ...], dict[str, str], dict[str, str]]:
    """(names, units, name -> header) of headers that may carry a unit in brackets."""
    names, units, header_of = [], {}, {}
    for h in headers:
        name, unit = split_header(h)
        names.append(name)
        units[name] = unit
        header_of[name] = h
    return tuple(names), units, header_of


def read_parquet(path: Path) -> Table:
    """A Parquet file: one experiment, columns read on demand (memory-mapped)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        pfile = pq.ParquetFile(path, memory_map=True)
    except Exception as exc:  # any failure of the parser: the file is not Parquet
        raise DataError(f"{path}: not a readable Parquet file: {exc}") from None
    schema = pfile.schema_arrow
    names, units, header_of = _named(path, list(schema.names))
    for name in names:
        meta = schema.field(header_of[name]).metadata or {}
        if b"unit" in meta:
            units[name] = meta[b"unit"].decode()

    def load(wanted: list[str]) -> dict[str, np.ndarray]:
        try:
            table = pfile.read(columns=[header_of[w] for w in wanted])
        except Exception as exc:  # a damaged file fails only when its pages are read
            raise DataError(f"{path}: cannot read columns {wanted}: {exc}") from None
        out = {}
        for w in wanted:
            col = table.column(header_of[w])
            if not (pa.types.is_integer(col.type) or pa.types.is_floating(col.type)):
                raise DataError(f"{path}: column {w!r} holds {col.type} values, not numbers")
            out[w] = col.to_numpy(zero_copy_only=False).astype(float, copy=False)
        return out

    return Table(path, names, units, load)


def _mat5_names(path: Path) -> list[str]:
    """Variable names of a MAT v5 file, also when some variables are MATLAB objects."""
    import scipy.io as sio
    from scipy.io.matlab import _mio5

    try:
        return [v[0] for v in sio.whosmat(path)]
    except Exception:  # objects scipy cannot list: scan the variable headers below
        pass
    names = []
    with open(path, "rb") as f:
        reader = _mio5.MatFile5Reader(f)
        reader.read_file_header()
        reader.initialize_read()
        while not reader.end_of_stream():
            try:
                hdr, next_pos = reader.read_var_header()
            except (TypeError, ValueError):  # undecodable MATLAB objects: no more names
                break
            name = hdr.name.decode("latin1") if isinstance(hdr.name, bytes) else hdr.name
            if name:
                names.append(name)
            f.seek(next_pos)
    if not names:
        raise ValueError("no variables")
    return names


def read_mat5(path: Path) -> Table:
    """A MATLAB v5 file: one experiment, variables read on demand."""
    import scipy.io as sio

    try:
        headers = _mat5_names(path)
    except Exception as exc:  # any failure of the parser: not a MAT v5 file
        raise DataError(f"{path}: not a readable MAT file: {exc}") from None
    names, units, header_of = _named(path, headers)

    def load(wanted: list[str]) -> dict[str, np.ndarray]:
        try:
            mat = sio.loadmat(path, variable_names=[header_of[w] for w in wanted])
        except Exception as exc:  # a damaged file fails only when its data are read
            raise DataError(f"{path}: cannot read variables {wanted}: {exc}") from None
        return {w: _vector(path, w, mat[header_of[w]]) for w in wanted}

    return Table(path, names, units, load)


def read_hdf5(path: Path) -> list[Table]:
    """An HDF5 (or MAT v7.3) file: the root, or every group, as one experiment each."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            tables = _hdf5_tables(path, f)
    except DataError:
        raise
    except Exception as exc:  # any failure of the parser: not an HDF5 file
        raise DataError(f"{path}: not a readable HDF5 file: {exc}") from None
    if not tables:
        raise DataError(f"{path}: the HDF5 file holds no datasets")
    return tables


def _hdf5_tables(path: Path, f: Any) -> list[Table]:
    import h5py

    groups = [("", f)] + [(k, g) for k, g in f.items() if isinstance(g, h5py.Group)]
    tables = []
    for label, group in groups:
        datasets = [k for k, d in group.items() if isinstance(d, h5py.Dataset)]
        if not datasets:
            continue
        names, units, header_of = _named(path, datasets)
        for name in names:
            attrs = group[header_of[name]].attrs
            for key in ("unit", "units"):
                if key in attrs:
                    value = attrs[key]
                    units[name] = value.decode() if isinstance(value, bytes) else str(value)
        tables.append(Table(path, names, units, _hdf5_loader(path, label, header_of), label))
    return tables


def _hdf5_loader(
    path: Path, label: str, header_of: dict[str, str]
) -> Callable[[list[str]], dict[str, np.ndarray]]:
    import h5py

    def load(wanted: list[str]) -> dict[str, np.ndarray]:
        try:
            with h5py.File(path, "r") as f:
                group = f[label] if label else f
                out = {}
                for w in wanted:
                    data = group[header_of[w]]
                    if data.dtype.kind not in "biuf":
                        raise DataError(f"{path}: {w!r} holds {data.dtype} values, not numbers")
                    out[w] = _vector(path, w, data[()])
        except DataError:
            raise
        except Exception as exc:  # a damaged file fails only when its data are read
            raise DataError(f"{path}: cannot read datasets {wanted}: {exc}") from None
        return out

    return load
