"""A structural check of an MCAP file before rosbags reads it.

rosbags' MCAP reader allocates whatever a record's length field says (a corrupted length of 2^40
is a ``MemoryError``, 2^63 an ``OverflowError``) and follows the footer's and the chunk indexes'
offsets without checking them. ``check_mcap`` walks the top-level records (opcode, uint64 length)
from the leading to the trailing magic, checks every length against the bytes left, every chunk's
declared sizes against its record and a cap, and every offset the summary section points at
against the records found: a damaged file is an ``InputError`` before anything is allocated.
The walk seeks over record bodies, so it costs one small read per top-level record.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

from gpnav.errors import InputError

MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 1 << 30  # 1 GiB: the unpacked size of one chunk gpnav will read
_FOOTER, _CHUNK, _CHUNK_INDEX = 0x02, 0x06, 0x08


def _damaged(problem: str, path: Path) -> InputError:
    return InputError(f"cannot read MCAP, damaged: {problem}", path)


@dataclass(frozen=True)
class _Chunk:
    length: int  # of the record body
    compression: str
    compressed_size: int
    uncompressed_size: int


def _chunk_header(body: bytes) -> tuple[int, str, int, int]:
    """(uncompressed_size, compression, compressed_size, header bytes) of a chunk record body."""
    _, _, uncompressed, _ = struct.unpack_from("<QQQI", body, 0)
    (name_len,) = struct.unpack_from("<I", body, 28)
    compression = body[32 : 32 + name_len].decode("ascii")
    (compressed,) = struct.unpack_from("<Q", body, 32 + name_len)
    return uncompressed, compression, compressed, 40 + name_len


def _chunk_index(body: bytes) -> tuple[int, int, str, int, int]:
    """(chunk_start_offset, chunk_length, compression, compressed, uncompressed) of an index."""
    _, _, start, length = struct.unpack_from("<QQQQ", body, 0)
    (map_len,) = struct.unpack_from("<I", body, 32)
    pos = 36 + map_len + 8  # past the message index offsets and message_index_length
    (name_len,) = struct.unpack_from("<I", body, pos)
    compression = body[pos + 4 : pos + 4 + name_len].decode("ascii")
    compressed, uncompressed = struct.unpack_from("<QQ", body, pos + 4 + name_len)
    return start, length, compression, compressed, uncompressed


def check_mcap(path: Path) -> None:
    """Raise ``InputError`` naming the first record of ``path`` that is cut short or declares
    sizes or offsets the file does not hold."""
    size = path.stat().st_size
    records: set[int] = set()
    chunks: dict[int, _Chunk] = {}
    indexes: list[tuple[int, bytes]] = []
    footer: bytes | None = None
    try:
        with open(path, "rb") as f:
            if f.read(8) != MAGIC:
                raise _damaged("no MCAP magic (not an MCAP file)", path)
            pos = 8
            while footer is None:
                head = f.read(9)
                if len(head) < 9:
                    raise _damaged(f"truncated, no footer (record at byte {pos})", path)
                op, (length,) = head[0], struct.unpack_from("<Q", head, 1)
                left = size - pos - 9
                if length > left:
                    raise _damaged(
                        f"record 0x{op:02x} at byte {pos} declares {length:,} "
                        f"bytes, {left:,} are left",
                        path,
                    )
                records.add(pos)
                if op in (_CHUNK, _CHUNK_INDEX, _FOOTER):
                    body = f.read(min(length, 1 << 16))
                    if op == _CHUNK:
                        chunks[pos] = _check_chunk(body, length, pos, path)
                    elif op == _CHUNK_INDEX:
                        indexes.append((pos, body))
                    else:
                        footer = body
                f.seek(pos + 9 + length)
                pos += 9 + length
            if f.read(8) != MAGIC or pos + 8 != size:
                raise _damaged("no closing magic after the footer", path)
        _check_summary(footer, records, chunks, indexes, path)
    except (struct.error, UnicodeDecodeError) as exc:  # a record body shorter than its fields
        raise _damaged(f"a record shorter than its fields ({exc})", path) from None


def _check_chunk(body: bytes, length: int, pos: int, path: Path) -> _Chunk:
    uncompressed, compression, compressed, header = _chunk_header(body)
    if compressed > length - header:
        raise _damaged(
            f"chunk at byte {pos} declares {compressed:,} compressed bytes in a "
            f"record of {length:,}",
            path,
        )
    if uncompressed > MAX_CHUNK_BYTES or (compression == "" and uncompressed != compressed):
        raise _damaged(
            f"chunk at byte {pos} declares {uncompressed:,} bytes unpacked "
            f"(at most {MAX_CHUNK_BYTES:,})",
            path,
        )
    return _Chunk(length, compression, compressed, uncompressed)


def _check_summary(
    footer: bytes | None,
    records: set[int],
    chunks: dict[int, _Chunk],
    indexes: list[tuple[int, bytes]],
    path: Path,
) -> None:
    summary_start, offsets_start = struct.unpack_from("<QQ", footer or b"", 0)
    for name, offset in (("summary", summary_start), ("summary offsets", offsets_start)):
        if offset and offset not in records:
            raise _damaged(f"footer's {name} offset {offset} is no record", path)
    for pos, body in indexes:
        start, length, compression, compressed, uncompressed = _chunk_index(body)
        chunk = chunks.get(start)
        if chunk is None or (length, compression, compressed, uncompressed) != (
            chunk.length + 9,
            chunk.compression,
            chunk.compressed_size,
            chunk.uncompressed_size,
        ):
            raise _damaged(f"the chunk index at byte {pos} does not match a chunk", path)
