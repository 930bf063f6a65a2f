"""Seeded mutations of valid input files, shared by the fuzz tests."""

from __future__ import annotations

import random
import re

_NUMBER = re.compile(rb"-?\d+(\.\d+)?(e-?\d+)?")
_EXTREMES = [b"nan", b"inf", b"-inf", b"1e308", b"-1e308", b"999999999999", b"-1", b"0",
             b"2147483648", b"1e-320", b"18446744073709551617"]  # fmt: skip


def mutate(data: bytes, rng: random.Random) -> tuple[str, bytes]:
    """One mutation of ``data``: returns (kind, mutated bytes)."""
    kind = rng.choice(
        ["truncate", "flip", "number", "huge-count", "encoding", "brace", "splice", "junk"]
    )
    b = bytearray(data)
    if kind == "truncate":
        return kind, bytes(b[: rng.randrange(0, max(1, len(b)))])
    if kind == "flip":
        for _ in range(rng.randint(1, 8)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
        return kind, bytes(b)
    if kind in ("number", "huge-count"):
        spans = [m.span() for m in _NUMBER.finditer(data)]
        if not spans:
            return kind, data
        for _ in range(rng.randint(1, 4)):
            s, e = rng.choice(spans)
            repl = rng.choice(_EXTREMES) if kind == "number" else b"2000000000"
            b = b[:s] + repl + b[e:]
            spans = [m.span() for m in _NUMBER.finditer(bytes(b))] or spans
        return kind, bytes(b)
    if kind == "encoding":
        text = data.decode("utf-8", errors="replace")
        enc = rng.choice(["utf-16", "utf-32", "latin-1", "cp932"])
        return kind, text.encode(enc, errors="replace")
    if kind == "brace":
        idx = [i for i, c in enumerate(b) if c in b"{}[]()"]
        for i in rng.sample(idx, min(len(idx), rng.randint(1, 3))):
            b[i] = ord(rng.choice("{}[]() "))
        return kind, bytes(b)
    if kind == "splice":
        i, j = sorted(rng.randrange(len(b)) for _ in range(2))
        k = rng.randrange(len(b))
        return kind, bytes(b[:k] + b[i:j] + b[k:])
    junk = bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
    k = rng.randrange(len(b))
    return kind, bytes(b[:k] + junk + b[k:])
