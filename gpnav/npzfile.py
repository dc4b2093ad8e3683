"""Reading ``.npz`` archives that may be damaged or hostile, without allocating what they declare.

``numpy.load`` trusts an archive: a header that declares 3e11 elements is allocated, a 1 GB zip
bomb is inflated, a bare ``.npy`` renamed ``.npz`` comes back as an array, a damaged deflate
stream raises ``zlib.error``. ``load_npz`` checks each member's declared size against a cap and
each array header against the member's size before reading any data, and turns every error of
the zip and npy layers into an ``InputError`` naming the file and the problem.
"""

from __future__ import annotations

import lzma
import math
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import IO

import numpy as np

from gpnav.errors import InputError, first_line

MAX_NPZ_BYTES = 1 << 29  # 512 MiB: the unpacked size of every array of one archive together

# What a damaged archive can raise from the zip, deflate, bzip2 (OSError) and lzma layers and from
# numpy's npy header parser (ValueError; UnicodeDecodeError of a member name is one too).
_ARCHIVE_ERRORS = (
    zipfile.BadZipFile,
    zlib.error,
    lzma.LZMAError,
    EOFError,
    OSError,
    ValueError,
    SyntaxError,  # an npy header that is no Python literal
    tokenize.TokenError,  # an npy header that does not even tokenize
    NotImplementedError,  # a compression method zipfile does not know
)


def load_npz(path: str | Path, keys: set[str] | None = None) -> dict[str, np.ndarray]:
    """The arrays of the archive at ``path`` (only ``keys`` when given), by name.

    Raises ``InputError`` when the file is not a zip archive, a member would unpack to more than
    ``MAX_NPZ_BYTES`` in all, an array header is malformed, declares an object or structured
    dtype, or declares more data than its member holds.
    """
    path = Path(path)
    try:
        if not zipfile.is_zipfile(path):
            raise InputError("not an NPZ archive (a bare .npy or another file renamed?)", path)
        with zipfile.ZipFile(path) as archive:
            members = [m for m in archive.infolist() if m.filename.endswith(".npy")]
            total = sum(m.file_size for m in members)
            if total > MAX_NPZ_BYTES:
                raise InputError(
                    f"NPZ arrays unpack to {total:,} bytes (at most {MAX_NPZ_BYTES:,} read)", path
                )
            arrays = {}
            for member in members:
                key = member.filename[: -len(".npy")]
                if keys is not None and key not in keys:
                    continue
                with archive.open(member) as f:
                    arrays[key] = _read_npy(f, member.file_size, key, path)
            return arrays
    except _ARCHIVE_ERRORS as exc:
        raise InputError(f"cannot read NPZ ({first_line(exc, with_type=True)})", path) from None


def _read_npy(f: IO[bytes], size: int, key: str, path: Path) -> np.ndarray:
    """One ``.npy`` member of ``size`` bytes; its header is checked before the data is read."""
    fmt = np.lib.format
    version = fmt.read_magic(f)
    if version == (1, 0):
        shape, fortran, dtype = fmt.read_array_header_1_0(f)
    elif version == (2, 0):
        shape, fortran, dtype = fmt.read_array_header_2_0(f)
    else:
        raise InputError(f"NPZ array {key!r}: unsupported npy version {version}", path)
    if dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None:
        raise InputError(f"NPZ array {key!r}: unsupported dtype {dtype} (plain numbers only)", path)
    count = math.prod(shape)
    need = count * dtype.itemsize
    header = f.tell()
    if need != size - header:
        raise InputError(
            f"NPZ array {key!r}: header declares shape {shape} of {dtype} ({need:,} bytes), "
            f"the archive holds {size - header:,}",
            path,
        )
    data = f.read(need)
    if len(data) != need:
        raise InputError(f"NPZ array {key!r} is truncated", path)
    array = np.frombuffer(bytearray(data), dtype=dtype, count=count)
    return array.reshape(shape, order="F" if fortran else "C")
