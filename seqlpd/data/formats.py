"""Readers for single point-cloud files: KITTI ``.bin``, ``.pcd``, ``.ply`` and ``.npy``.

Every reader returns float32 ``(N, 3)`` or ``(N, 4)`` points with non-finite rows removed
(and counted in a warning) and raises :class:`~seqlpd.errors.DataError` naming the file when
it cannot be read. Nothing unreadable is ever replaced by zeros.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from seqlpd.data.ply import read_ply
from seqlpd.errors import DataError

logger = logging.getLogger(__name__)

#: Extensions of the scan files this module can read.
SCAN_EXTENSIONS: tuple[str, ...] = (".bin", ".pcd", ".ply", ".npy")

_PCD_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4",
              ("U", 8): "u8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8"}
_INTENSITY_NAMES = ("intensity", "reflectance", "i", "remission")


def finalize_points(points: np.ndarray, source: str | os.PathLike[str]) -> np.ndarray:
    """Drop rows with NaN or inf (logging how many), and refuse an empty scan.

    ``source`` names the file in the warning and in the error.
    """
    if np.iscomplexobj(points):
        raise DataError(f"{source}: points are complex numbers ({np.asarray(points).dtype}); "
                        f"a scan holds real coordinates")
    pts = np.asarray(points, dtype=np.float32)
    if pts.ndim != 2 or pts.shape[1] < 3:
        raise DataError(f"{source}: expected (N, 3) or (N, 4) points, got shape {pts.shape}")
    total = pts.shape[0]
    finite = np.isfinite(pts).all(axis=1)
    n_bad = int(total - finite.sum())
    if n_bad:
        logger.warning("%s: dropped %d of %d points with NaN or inf values", source, n_bad, total)
        pts = pts[finite]
    if pts.shape[0] == 0:
        why = f"all {total} points were NaN or inf" if total else "the file holds no points"
        raise DataError(f"{source}: empty scan ({why}); a scan needs at least one finite point")
    return np.ascontiguousarray(pts)


def read_bin(path: str | os.PathLike[str], *, columns: int = 4,
             dtype: str = "float32") -> np.ndarray:
    """Read a KITTI-style raw binary scan: ``columns`` values of ``dtype`` per point."""
    p = Path(path)
    item = np.dtype(dtype).itemsize * columns
    size = _size(p)
    if size % item:
        raise DataError(f"{p}: truncated or not a {columns}x{dtype} point file: {size} bytes is "
                        f"not a multiple of the point size {item} bytes "
                        f"({size // item} whole points and {size % item} stray bytes)")
    data = np.fromfile(p, dtype=dtype).reshape(-1, columns)
    return finalize_points(data, p)


def read_npy(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an ``(N, 3)`` or ``(N, 4)`` numeric ``.npy`` array (pickles are refused)."""
    p = Path(path)
    try:
        data = np.load(p, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise DataError(f"{p}: not a readable .npy array of points ({exc})") from exc
    real = np.issubdtype(data.dtype, np.floating) or np.issubdtype(data.dtype, np.integer)
    if data.ndim != 2 or data.shape[1] not in (3, 4) or not real:
        raise DataError(f"{p}: expected a numeric (N, 3) or (N, 4) array of real numbers "
                        f"(float or int), got {data.dtype} with shape {data.shape}")
    return finalize_points(data, p)


def parse_pcd_header(raw: bytes, path: Path) -> tuple[dict[str, list[str]], int]:
    """Parse the text header of a PCD file; return its fields and the data offset in bytes."""
    header: dict[str, list[str]] = {}
    pos = 0
    while True:
        end = raw.find(b"\n", pos)
        if end < 0:
            raise DataError(f"{path}: PCD header has no DATA line (not a PCD file?)")
        line = raw[pos:end].decode("ascii", errors="replace").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        header[key.upper()] = values
        if key.upper() == "DATA":
            return header, pos
        if len(header) > 20:
            raise DataError(f"{path}: PCD header is too long or malformed near {line[:40]!r}")


def _pcd_dtype(header: dict[str, list[str]], path: Path) -> np.dtype:
    fields = header.get("FIELDS", [])
    sizes = header.get("SIZE", [])
    types = header.get("TYPE", [])
    counts = header.get("COUNT", ["1"] * len(fields))
    layout = f"FIELDS {' '.join(fields)} SIZE {' '.join(sizes)} TYPE {' '.join(types)}"
    if not fields or not (len(fields) == len(sizes) == len(types) == len(counts)):
        raise DataError(f"{path}: unknown PCD field layout ({layout}): FIELDS, SIZE, TYPE and "
                        f"COUNT must list one entry per field")
    if not {"x", "y", "z"} <= set(fields):
        raise DataError(f"{path}: unknown PCD field layout ({layout}): fields x, y and z are "
                        f"required")
    parts: list[tuple[str, str] | tuple[str, str, tuple[int]]] = []
    for i, (name, size, typ, count) in enumerate(zip(fields, sizes, types, counts, strict=True)):
        code = _PCD_TYPES.get((typ.upper(), int(size)))
        if code is None:
            raise DataError(f"{path}: unknown PCD field layout ({layout}): field {name!r} has "
                            f"TYPE {typ} SIZE {size}; valid: F 4/8, U or I 1/2/4/8")
        if name in ("x", "y", "z") and int(count) != 1:
            raise DataError(f"{path}: unknown PCD field layout ({layout}): field {name!r} has "
                            f"COUNT {count}; x, y and z must be scalars")
        # Names like "_" are padding in PCL files; make them unique for numpy.
        key = name if name not in [p[0] for p in parts] else f"{name}_{i}"
        parts.append((key, "<" + code, (int(count),)) if int(count) > 1 else (key, "<" + code))
    return np.dtype(parts)


def read_pcd(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an ASCII or binary PCD file (organised clouds with NaNs included).

    Exactly the declared ``POINTS`` are read; trailing data is reported in the log. Points
    are x, y, z and, when present, the intensity field.
    """
    p = Path(path)
    raw = read_bytes(p)
    header, offset = parse_pcd_header(raw, p)
    dtype = _pcd_dtype(header, p)
    n = _declared_points(header, p)
    mode = header["DATA"][0].lower() if header["DATA"] else ""
    if mode == "binary":
        need = n * dtype.itemsize
        body = raw[offset:]
        if len(body) < need:
            raise DataError(f"{p}: truncated PCD: {n} points of {dtype.itemsize} bytes need "
                            f"{need} bytes of data, the file has {len(body)}")
        if len(body) > need:
            logger.info("%s: read the %d declared points; ignored %d bytes of trailing data",
                        p, n, len(body) - need)
        rec = np.frombuffer(body, dtype=dtype, count=n)
    elif mode == "ascii":
        rec = _read_pcd_ascii(raw[offset:], dtype, n, p)
    else:
        raise DataError(f"{p}: PCD DATA {' '.join(header['DATA'])!r} is not supported; "
                        f"valid: ascii, binary (convert binary_compressed with pcl_convert_pcd_"
                        f"ascii_binary)")
    cols = [rec["x"], rec["y"], rec["z"]]
    inten = next((f for f in _INTENSITY_NAMES if f in (dtype.names or ())), None)
    if inten is not None and rec[inten].ndim == 1:
        cols.append(rec[inten])
    return finalize_points(np.stack([c.astype(np.float32) for c in cols], axis=1), p)


def _declared_points(header: dict[str, list[str]], path: Path) -> int:
    try:
        if "POINTS" in header:
            n = int(header["POINTS"][0])
        else:
            n = int(header["WIDTH"][0]) * int(header.get("HEIGHT", ["1"])[0])
    except (KeyError, IndexError, ValueError) as exc:
        raise DataError(f"{path}: PCD header lacks a valid POINTS or WIDTH/HEIGHT") from exc
    if n < 0:
        key = "POINTS" if "POINTS" in header else "WIDTH x HEIGHT"
        raise DataError(f"{path}: PCD header declares {key} {n}; a point count must be 0 or "
                        f"more")
    return n


def _read_pcd_ascii(body: bytes, dtype: np.dtype, n: int, path: Path) -> np.ndarray:
    lines = [ln for ln in body.decode("ascii", errors="replace").splitlines() if ln.strip()]
    if len(lines) < n:
        raise DataError(f"{path}: truncated PCD: {n} points declared, {len(lines)} data lines")
    if len(lines) > n:
        logger.info("%s: read the %d declared points; ignored %d trailing lines",
                    path, n, len(lines) - n)
    width = sum(int(np.prod(dtype[name].shape)) or 1 for name in dtype.names or ())
    try:
        flat = np.array([ln.split() for ln in lines[:n]], dtype=np.float64)
    except ValueError as exc:
        raise DataError(f"{path}: PCD ASCII data is not numeric or rows differ in length "
                        f"(expected {width} values per row)") from exc
    if flat.ndim != 2 or flat.shape[1] != width:
        raise DataError(f"{path}: PCD ASCII rows have {flat.shape[-1]} values, the header "
                        f"declares {width}")
    out = np.empty(n, dtype=[(name, "<f8") for name in dtype.names or ()])
    col = 0
    for name in dtype.names or ():
        k = int(np.prod(dtype[name].shape)) or 1
        out[name] = flat[:, col]
        col += k
    return out


def read_points(path: str | os.PathLike[str]) -> np.ndarray:
    """Read one scan file of any supported format, chosen by its extension.

    Whatever a malformed file makes a reader trip on (a header field that is not a number,
    a property without a name, a folder where a file should be) is a DataError naming the
    file, never a bare ValueError or IndexError."""
    p = Path(path)
    ext = p.suffix.lower()
    readers = {".bin": read_bin, ".pcd": read_pcd, ".npy": read_npy,
               ".ply": lambda q: finalize_points(read_ply(q), q)}
    if ext not in readers:
        raise DataError(f"{p}: unsupported scan format {ext!r}; valid: "
                        f"{', '.join(SCAN_EXTENSIONS)}")
    if p.is_dir():
        raise DataError(f"{p}: a folder, not a scan file")
    try:
        points: np.ndarray = readers[ext](p)
    except DataError:
        raise  # already names the file and the fault (DataError is a ValueError too)
    except (ValueError, IndexError, KeyError, TypeError, OverflowError) as exc:
        raise DataError(f"{p}: malformed {ext[1:].upper()} file ({type(exc).__name__}: "
                        f"{exc})") from exc
    return points


def read_bytes(p: Path) -> bytes:
    """The whole file, or a DataError naming it."""
    try:
        return p.read_bytes()
    except OSError as exc:
        raise DataError(f"{p}: cannot read file ({exc.strerror})") from exc


def _size(p: Path) -> int:
    try:
        return p.stat().st_size
    except OSError as exc:
        raise DataError(f"{p}: cannot read scan file ({exc.strerror})") from exc
