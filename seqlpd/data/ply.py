"""A small reader for the vertex element of PLY files (ASCII and binary, either byte order)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from seqlpd.errors import DataError

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_INTENSITY = ("intensity", "reflectance", "scalar_intensity", "remission")


def read_ply(path: str | os.PathLike[str]) -> np.ndarray:
    """Read the vertices of a PLY file as ``(N, 3)`` or ``(N, 4)`` (with intensity) float32.

    The vertex element must come first and hold scalar properties only (faces after it are
    ignored). Non-finite rows are not filtered here; callers use ``finalize_points``.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise DataError(f"{p}: cannot read file ({exc.strerror})") from exc
    if not raw.startswith(b"ply"):
        raise DataError(f"{p}: not a PLY file (it does not start with 'ply')")
    end = raw.find(b"end_header")
    if end < 0:
        raise DataError(f"{p}: PLY header has no end_header line")
    body_start = raw.find(b"\n", end) + 1
    lines = raw[:end].decode("ascii", errors="replace").splitlines()
    fmt, n, props = _parse_header(lines, p)
    if fmt not in _FORMATS:
        raise DataError(f"{p}: PLY format {fmt!r} is unknown; valid: {', '.join(_FORMATS)}")
    names = [name for name, _ in props]
    if not {"x", "y", "z"} <= set(names):
        raise DataError(f"{p}: PLY vertex properties {names} lack x, y or z")
    body = raw[body_start:]
    if fmt == "ascii":
        rows = body.decode("ascii", errors="replace").splitlines()[:n]
        if len(rows) < n:
            raise DataError(f"{p}: truncated PLY: {n} vertices declared, {len(rows)} lines")
        try:
            flat = np.array([r.split()[: len(props)] for r in rows], dtype=np.float64)
        except ValueError as exc:
            raise DataError(f"{p}: PLY ASCII vertex rows are not numeric or differ in "
                            f"length (expected {len(props)} values)") from exc
        if n == 0:
            flat = flat.reshape(0, len(props))
        if flat.shape[1] != len(props):
            raise DataError(f"{p}: PLY ASCII vertex rows have {flat.shape[1]} values, the "
                            f"header declares {len(props)} properties ({', '.join(names)})")
        rec = {name: flat[:, i] for i, name in enumerate(names)}
    else:
        dtype = np.dtype([(name, _FORMATS[fmt] + code) for name, code in props])
        if len(body) < n * dtype.itemsize:
            raise DataError(f"{p}: truncated PLY: {n} vertices of {dtype.itemsize} bytes need "
                            f"{n * dtype.itemsize} bytes, the file has {len(body)}")
        arr = np.frombuffer(body, dtype=dtype, count=n)
        rec = {name: arr[name] for name in names}
    cols = [rec["x"], rec["y"], rec["z"]]
    inten = next((f for f in _INTENSITY if f in rec), None)
    if inten is not None:
        cols.append(rec[inten])
    return np.stack([np.asarray(c, dtype=np.float32) for c in cols], axis=1)


def _parse_header(lines: list[str], p: Path) -> tuple[str, int, list[tuple[str, str]]]:
    fmt = ""
    n = -1
    props: list[tuple[str, str]] = []
    element = None
    for line in lines[1:]:
        tok = line.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            fmt = tok[1]
        elif tok[0] == "element":
            if element == "vertex":
                break  # only the vertex element is read; it must come first
            element = tok[1]
            if element != "vertex":
                raise DataError(f"{p}: PLY element {element!r} precedes 'vertex'; only files "
                                f"whose first element is vertex are supported")
            try:
                n = int(tok[2])
            except (IndexError, ValueError):
                n = -1
            if n < 0:
                raise DataError(f"{p}: malformed PLY header line {line.strip()!r}: the vertex "
                                f"count must be a whole number, 0 or more")
        elif tok[0] == "property" and element == "vertex":
            if len(tok) < 3:
                raise DataError(f"{p}: malformed PLY header line {line.strip()!r}: a property "
                                f"needs a type and a name, e.g. 'property float x'")
            if tok[1] == "list":
                raise DataError(f"{p}: PLY vertex property {tok[-1]!r} is a list; vertex "
                                f"properties must be scalars")
            code = _PLY_TYPES.get(tok[1])
            if code is None:
                raise DataError(f"{p}: PLY property type {tok[1]!r} is unknown; valid: "
                                f"{', '.join(sorted(_PLY_TYPES))}")
            props.append((tok[2], code))
    if n < 0:
        raise DataError(f"{p}: PLY header declares no vertex element")
    return fmt, n, props
