"""What any one input may cost, checked before the memory is spent.

Pure standard library (no pxr, no numpy) so the adapters, the USD reader and the batch runner
share one set of limits and one way of saying which was hit:

* ``max_input_bytes``: bytes of an input after decompression: the file itself, an archive
  member, a glTF buffer, the arrays a file declares. Default 1 GiB, far above real hair assets
  (a 1M-face hair mesh is about 70 MB of ``.usda``, 13 MB of ``.usdc``).
* ``MAX_INFLATE_RATIO``: a compressed archive member may not inflate more than this many times
  its compressed size (past the first ``RATIO_GRACE_BYTES``). Real ``.mqo`` text deflates 3-10x;
  a decompression bomb 500-1000x. Checked while inflating, so a bomb is refused after a few
  hundred MB at most, whatever its headers claim.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

from .errors import LimitError

DEFAULT_MAX_INPUT_BYTES = 1 << 30
MAX_INFLATE_RATIO = 100
RATIO_GRACE_BYTES = 1 << 20
_CHUNK = 1 << 20

_UNITS = {
    "": 1,
    "b": 1,
    "k": 1000,
    "kb": 1000,
    "m": 1000**2,
    "mb": 1000**2,
    "g": 1000**3,
    "gb": 1000**3,
    "t": 1000**4,
    "tb": 1000**4,
    "kib": 1 << 10,
    "mib": 1 << 20,
    "gib": 1 << 30,
    "tib": 1 << 40,
}
_SIZE = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*([a-zA-Z]*)\s*$")


def parse_bytes(text: str) -> int:
    """``"512MB"``, ``"2GiB"``, ``"1e9"`` or ``"1000000"`` -> bytes (positive int)."""
    m = _SIZE.match(text)
    unit = m.group(2).lower() if m else ""
    if m is None or unit not in _UNITS:
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"expected a size such as 512MB or 2GiB, got {text!r}") from None
        unit_mult = 1
    else:
        value, unit_mult = float(m.group(1)), _UNITS[unit]
    n = int(value * unit_mult)
    if not n >= 1:
        raise ValueError(f"size must be positive, got {text!r}")
    return n


def format_bytes(n: int) -> str:
    """1073741824 -> '1 GiB', 3000000 -> '2.9 MiB'."""
    for unit, size in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            v = n / size
            return f"{v:.0f} {unit}" if v == int(v) else f"{v:.1f} {unit}"
    return f"{n} bytes"


def too_big(what: str, size: int, limit: int, file: str) -> LimitError:
    """The one-line refusal for ``size`` bytes over ``--max-input-bytes``."""
    return LimitError(
        f"{what} is {format_bytes(size)}, over the --max-input-bytes limit of "
        f"{format_bytes(limit)}",
        file=file,
    )


def check_file_size(path: Path, limit: int) -> int:
    """The size of ``path`` on disk; LimitError past ``limit``."""
    size = path.stat().st_size
    if size > limit:
        raise too_big("the file", size, limit, str(path))
    return size


def read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, limit: int, file: str) -> bytes:
    """Inflate one archive member, refusing it as soon as it passes either limit.

    The declared sizes are checked first (cheap), then the real ones while inflating, since a
    hostile archive can declare anything: at most the smaller limit plus one chunk is ever
    held. (``zipfile`` itself stops at the declared size and then fails the CRC check.)
    """
    name = info.filename
    if info.file_size > limit:
        raise too_big(f"archive member {name!r} (declared)", info.file_size, limit, file)
    ratio_cap = max(RATIO_GRACE_BYTES, MAX_INFLATE_RATIO * max(info.compress_size, 1))
    if info.compress_type != zipfile.ZIP_STORED and info.file_size > ratio_cap:
        raise _ratio_error(name, info.compress_size, file)
    parts: list[bytes] = []
    total = 0
    with zf.open(info) as stream:
        while True:
            chunk = stream.read(_CHUNK)
            if not chunk:
                break
            total += len(chunk)
            if total > limit:
                raise too_big(f"archive member {name!r} (inflated)", total, limit, file)
            if info.compress_type != zipfile.ZIP_STORED and total > ratio_cap:
                raise _ratio_error(name, info.compress_size, file)
            parts.append(chunk)
    return b"".join(parts)


def _ratio_error(name: str, compressed: int, file: str) -> LimitError:
    return LimitError(
        f"archive member {name!r} inflates more than {MAX_INFLATE_RATIO}x its "
        f"{format_bytes(compressed)} (the inflate-ratio limit for decompression bombs); "
        "unpack it yourself if it is genuine",
        file=file,
    )


__all__ = [
    "DEFAULT_MAX_INPUT_BYTES",
    "MAX_INFLATE_RATIO",
    "LimitError",
    "check_file_size",
    "format_bytes",
    "parse_bytes",
    "read_member",
    "too_big",
]
