"""Atomic file output: write beside the target, then rename over it.

A run killed at any moment leaves the previous file or none, never half a file; the temp file
of a killed run is removed by the next run that writes the same target.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputError


def temp_path(output: Path, pid: int) -> Path:
    return output.with_name(f".{output.name}.tmp{pid}{output.suffix}")


def remove_stale_temps(output: Path) -> None:
    """Temp files of earlier runs that were killed before they could rename them.

    Ours are ``.<name>.tmp<pid><suffix>``; a writer may add its own temp beside it (USD's
    safe-output file writes ``.<name>.tmp<pid>.XXXXXX`` first), so any ``.<name>.tmp<pid>*``
    of a process that no longer runs goes.
    """
    prefix = f".{output.name}.tmp"
    for tmp in output.parent.glob(f"{prefix}*"):
        pid = tmp.name[len(prefix) :].split(".", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass  # alive but not ours to signal: leave it


@contextmanager
def atomic_output(output: Path, what: str = "output") -> Iterator[Path]:
    """Yield a temp path to write; on success it replaces ``output``, on any failure it goes."""
    remove_stale_temps(output)
    tmp = temp_path(output, os.getpid())
    try:
        yield tmp
        os.replace(tmp, output)
    except OSError as exc:
        raise OutputError(f"cannot write {what}: {exc.strerror or exc}", file=str(output)) from None
    finally:
        if tmp.exists():
            tmp.unlink()
