"""A USD file's declared sizes, checked before USD opens it (no pxr here).

USD trusts the counts a crate (``.usdc``) file declares: a 13 KB file whose face-index array
claims 300 million entries opens and reads 1.2 GB, and one whose spec table claims 300 million
specs takes 20+ GB before failing. So before ``Usd.Stage.Open``:

* the file (and each ``.usdz`` member) must fit ``max_input_bytes``; ``.usdz`` members must lie
  inside the archive, stored as the format requires (no compression to inflate);
* in every crate: the table of contents and sections must lie inside the file, each count of
  the structural sections (tokens, fields, field sets, paths, specs) must be no more than its
  compressed bytes can encode (``_PER_BYTE`` integers a byte: USD's integer coding takes 2 bits
  an integer before LZ4, whose ratio is at most 255), and every array value must fit the limit
  and, stored plain, the bytes after it (compressed, the ratio).

Layout as read from OpenUSD's ``crateFile.cpp`` (bootstrap, TOC, structural sections of
version 0.4+, value reps). Time-sampled arrays are not walked: their counts stay USD's to check.
"""

from __future__ import annotations

import mmap
import struct
import zipfile
from pathlib import Path

from ..errors import InputError, LimitError
from ..limits import check_file_size, format_bytes, too_big

CRATE_MAGIC = b"PXR-USDC"
_PER_BYTE = 4 * 256  # integers one compressed byte can decode to, at most
_SLACK = 1024
_LZ4_RATIO = 256

# crate type enum -> bytes per element of an array of it (crateDataTypes.h)
_ELEMENT = {
    1: 1, 2: 1, 3: 4, 4: 4, 5: 8, 6: 8, 7: 2, 8: 4, 9: 8, 10: 4, 11: 4, 12: 4,
    13: 32, 14: 72, 15: 128, 16: 32, 17: 16, 18: 8, 19: 16, 20: 8, 21: 4, 22: 8,
    23: 24, 24: 12, 25: 6, 26: 12, 27: 32, 28: 16, 29: 8, 30: 16, 56: 8,
}  # fmt: skip
_INT_TYPES = {3, 4, 5, 6}
_FLOAT_TYPES = {7, 8, 9}


def check_usd_file(path: Path, limit: int) -> None:
    """Refuse ``path`` (LimitError / InputError) if what it declares is over ``limit`` or lies."""
    file = str(path)
    size = check_file_size(path, limit)
    if size < 8:
        return
    with path.open("rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        with memoryview(mm) as mv:  # released before the map closes, even on an error
            if mv[:8] == CRATE_MAGIC:
                _Crate(mv, limit, file).check()
            elif mv[:4] == b"PK\x03\x04":
                _check_usdz(f, mv, limit, file)


def _check_usdz(f, mm: memoryview, limit: int, file: str) -> None:
    try:
        zf = zipfile.ZipFile(f)
    except (zipfile.BadZipFile, OSError) as exc:
        raise InputError(f"not a readable .usdz (zip) archive: {exc}", file=file) from None
    total = 0
    with zf:
        for info in zf.infolist():
            where = f"{file}[{info.filename}]"
            total += info.file_size
            if total > limit:
                raise too_big("the .usdz members (declared)", total, limit, file)
            if info.compress_type != zipfile.ZIP_STORED or info.compress_size != info.file_size:
                raise InputError(
                    f"member {info.filename!r} is compressed; .usdz members must be stored",
                    file=file,
                )
            h = info.header_offset
            if h + 30 > len(mm) or mm[h : h + 4] != b"PK\x03\x04":
                raise InputError(f"member {info.filename!r}: no local header", file=file)
            name_len, extra_len = struct.unpack_from("<HH", mm, h + 26)
            start = h + 30 + name_len + extra_len
            if start + info.file_size > len(mm):
                raise LimitError(
                    f"member {info.filename!r} declares {format_bytes(info.file_size)}, "
                    f"past the end of the archive",
                    file=file,
                )
            with mm[start : start + info.file_size] as member:
                if member[:8] == CRATE_MAGIC:
                    _Crate(member, limit, where).check()


class _Crate:
    def __init__(self, buf: memoryview, limit: int, file: str):
        self.buf = buf
        self.n = len(buf)
        self.limit = limit
        self.file = file

    def corrupt(self, what: str) -> InputError:
        return InputError(f"corrupt crate file: {what}", file=self.file)

    def lie(self, what: str, count: int, nbytes: int) -> LimitError:
        return LimitError(
            f"crate {what} declares {count:,} elements that its {nbytes:,} bytes cannot hold "
            "(element count against the bytes that hold them)",
            file=self.file,
        )

    def u64(self, pos: int, what: str) -> int:
        if not 0 <= pos <= self.n - 8:
            raise self.corrupt(f"{what} past the end of the file")
        return struct.unpack_from("<Q", self.buf, pos)[0]

    def ints(self, pos: int, end: int, count: int, what: str) -> int:
        """A compressed integer stream (u64 size, bytes) of ``count``; returns its end."""
        csize = self.u64(pos, what)
        if pos + 8 + csize > end:
            raise self.corrupt(f"{what} runs past its section")
        if count > _PER_BYTE * csize + _SLACK:
            raise self.lie(what, count, csize)
        return pos + 8 + csize

    def _sections(self) -> dict[str, tuple[int, int]]:
        toc = struct.unpack_from("<q", self.buf, 16)[0]
        nsec = self.u64(toc, "table of contents")
        if nsec > 64 or toc + 8 + 32 * nsec > self.n:
            raise self.corrupt("table of contents past the end of the file")
        sections: dict[str, tuple[int, int]] = {}
        for k in range(nsec):
            raw, start, size = struct.unpack_from("<16sqq", self.buf, toc + 8 + 32 * k)
            name = raw.split(b"\0", 1)[0].decode("ascii", "replace")
            if start < 0 or size < 0 or start + size > self.n:
                raise self.corrupt(f"section {name} past the end of the file")
            sections[name] = (start, start + size)
        return sections

    def check(self) -> None:
        if self.n < 88:
            raise self.corrupt("shorter than its header")
        version = tuple(self.buf[8:11])
        sections = self._sections()
        decoded = 0
        if version >= (0, 4, 0):
            decoded += self._structure(sections)
        if version >= (0, 4, 0) and "FIELDS" in sections:
            decoded += self._values(sections["FIELDS"], version)
        if decoded > self.limit:
            raise too_big("the data the crate declares", decoded, self.limit, self.file)

    def _structure(self, sections: dict[str, tuple[int, int]]) -> int:
        decoded = 0
        if "TOKENS" in sections:
            start, end = sections["TOKENS"]
            ntok, usize, csize = (self.u64(start + 8 * i, "TOKENS") for i in range(3))
            if start + 24 + csize > end:
                raise self.corrupt("TOKENS runs past its section")
            if usize > _LZ4_RATIO * csize + _SLACK:
                raise self.lie("TOKENS text", usize, csize)
            if ntok > usize:
                raise self.lie("TOKENS", ntok, usize)
            decoded += usize + 32 * ntok
        if "STRINGS" in sections:
            start, end = sections["STRINGS"]
            count = self.u64(start, "STRINGS")
            if 8 + 4 * count > end - start:
                raise self.lie("STRINGS", count, end - start)
            decoded += 4 * count
        if "FIELDSETS" in sections:
            start, end = sections["FIELDSETS"]
            count = self.u64(start, "FIELDSETS")
            self.ints(start + 8, end, count, "FIELDSETS")
            decoded += 4 * count
        if "PATHS" in sections:
            start, end = sections["PATHS"]
            npaths, nenc = self.u64(start, "PATHS"), self.u64(start + 8, "PATHS")
            pos = start + 16
            for part in ("path indexes", "element tokens", "jumps"):
                pos = self.ints(pos, end, nenc, f"PATHS {part}")
            if npaths > _PER_BYTE * (end - start) + _SLACK:
                raise self.lie("PATHS", npaths, end - start)
            decoded += 16 * max(npaths, nenc)
        if "SPECS" in sections:
            start, end = sections["SPECS"]
            count = self.u64(start, "SPECS")
            pos = start + 8
            for part in ("paths", "field sets", "types"):
                pos = self.ints(pos, end, count, f"SPECS {part}")
            decoded += 24 * count
        return decoded

    def _values(self, fields: tuple[int, int], version: tuple[int, ...]) -> int:
        start, end = fields
        nfields = self.u64(start, "FIELDS")
        pos = self.ints(start + 8, end, nfields, "FIELDS")
        rsize = self.u64(pos, "FIELDS value reps")
        if pos + 8 + rsize > end:
            raise self.corrupt("FIELDS value reps run past their section")
        if 8 * nfields > _LZ4_RATIO * rsize + _SLACK:
            raise self.lie("FIELDS value reps", nfields, rsize)
        try:
            raw = _fast_decompress(bytes(self.buf[pos + 8 : pos + 8 + rsize]), 8 * nfields)
        except ValueError as exc:
            raise self.corrupt(f"FIELDS value reps: {exc}") from None
        reps = struct.unpack(f"<{len(raw) // 8}Q", raw[: len(raw) // 8 * 8])
        wide = version >= (0, 7, 0)  # array sizes are u64 from 0.7 on, u32 before
        decoded = 0
        for off, kind, compressed in _arrays(reps):
            decoded += self._array(off, kind, compressed, wide, version)
        return decoded

    def array_sizes(self) -> list[tuple[int, int, bool]]:
        """(file offset of its size, crate type, compressed) of every array value (tests)."""
        start, end = self._sections()["FIELDS"]
        nfields = self.u64(start, "FIELDS")
        pos = self.ints(start + 8, end, nfields, "FIELDS")
        rsize = self.u64(pos, "FIELDS value reps")
        raw = _fast_decompress(bytes(self.buf[pos + 8 : pos + 8 + rsize]), 8 * nfields)
        return list(_arrays(struct.unpack(f"<{len(raw) // 8}Q", raw)))

    def section_starts(self) -> dict[str, tuple[int, int]]:
        return self._sections()

    def _array(self, off: int, kind: int, compressed: bool, wide: bool, version) -> int:
        if wide:
            count, pos = self.u64(off, "array size"), off + 8
        else:
            if off + 4 > self.n:
                raise self.corrupt("array size past the end of the file")
            count, pos = struct.unpack_from("<I", self.buf, off)[0], off + 4
        nbytes = count * _ELEMENT[kind]
        if nbytes > self.limit:
            raise too_big(f"an array of {count:,} elements", nbytes, self.limit, self.file)
        if compressed and version >= (0, 5, 0) and kind in _INT_TYPES:
            self.ints(pos, self.n, count, "array")
        elif compressed and version >= (0, 6, 0) and kind in _FLOAT_TYPES:
            if pos >= self.n:
                raise self.corrupt("array past the end of the file")
            code = self.buf[pos]
            if code == ord("i"):
                self.ints(pos + 1, self.n, count, "array")
            elif code == ord("t"):
                if pos + 5 > self.n:
                    raise self.corrupt("array past the end of the file")
                lut = struct.unpack_from("<I", self.buf, pos + 1)[0]
                self.ints(pos + 5 + lut * _ELEMENT[kind], self.n, count, "array")
        elif not compressed and pos + nbytes > self.n:
            raise self.lie("array", count, self.n - pos)
        return nbytes


def _arrays(reps) -> list[tuple[int, int, bool]]:
    """(offset, type, compressed) of the distinct out-of-line array values among ``reps``."""
    out, seen = [], set()
    for rep in reps:
        if not rep >> 63 or (rep >> 62) & 1:  # not an array, or inlined
            continue
        kind, off = (rep >> 48) & 0xFF, rep & ((1 << 48) - 1)
        if kind in _ELEMENT and off and off not in seen:
            seen.add(off)
            out.append((off, kind, bool((rep >> 61) & 1)))
    return out


def _fast_decompress(src: bytes, out_size: int) -> bytes:
    """TfFastCompression: a chunk count byte, then one LZ4 block (or sized chunks)."""
    if not src:
        raise ValueError("empty")
    chunks = src[0]
    if chunks == 0:
        return _lz4_block(src[1:], out_size)
    out, pos = bytearray(), 1
    for _ in range(chunks):
        if pos + 4 > len(src):
            raise ValueError("truncated chunk")
        size = struct.unpack_from("<i", src, pos)[0]
        pos += 4
        out += _lz4_block(src[pos : pos + size], out_size - len(out))
        pos += size
    return bytes(out)


def _lz4_length(src: bytes, i: int, length: int, what: str) -> tuple[int, int]:
    """A token's 4-bit ``length`` with its extension bytes (15 says more follow, each 255
    says another); returns the length and the index past them."""
    if length == 15:
        while True:
            if i >= len(src):
                raise ValueError(f"truncated LZ4 {what} length")
            b = src[i]
            i += 1
            length += b
            if b != 255:
                break
    return length, i


def _lz4_block(src: bytes, out_size: int) -> bytes:
    """Decode one LZ4 block, never past ``out_size`` bytes."""
    dst = bytearray()
    i, n = 0, len(src)
    while i < n:
        token = src[i]
        i += 1
        lit, i = _lz4_length(src, i, token >> 4, "literal")
        if i + lit > n or len(dst) + lit > out_size:
            raise ValueError("LZ4 literals run past the data")
        dst += src[i : i + lit]
        i += lit
        if i >= n:
            break
        if i + 2 > n:
            raise ValueError("truncated LZ4 offset")
        offset = src[i] | (src[i + 1] << 8)
        i += 2
        match, i = _lz4_length(src, i, token & 15, "match")
        match += 4
        if offset == 0 or offset > len(dst) or len(dst) + match > out_size:
            raise ValueError("LZ4 match outside the data")
        begin = len(dst) - offset
        if offset >= match:
            dst += dst[begin : begin + match]
        else:  # overlapping: the last `offset` bytes repeat
            pattern = bytes(dst[begin:])
            dst += (pattern * (match // offset + 1))[:match]
    return bytes(dst)
