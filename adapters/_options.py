"""Options shared by every adapter (kept apart so format modules can import it)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

from hairrig_usd.errors import UsageError
from hairrig_usd.limits import DEFAULT_MAX_INPUT_BYTES


@dataclass(frozen=True)
class AdapterOptions:
    """How a file is turned into a stage.

    ``up_axis``: ``"Y"`` or ``"Z"``; None = the format's default (OBJ, MQO, glTF: Y).
    ``meters_per_unit``: None = the format's default (OBJ 1.0, MQO 0.001 i.e. millimetres,
    glTF 1.0).
    ``include_hidden``: also load objects the file marks hidden (MQO ``visible 0``).
    ``merge_groups``: OBJ ``o``/``g`` parts become one prim.
    ``max_input_bytes``: the most bytes a file, an archive member, a buffer or the arrays a file
    declares may take once decompressed (see :mod:`hairrig_usd.limits`); past it the file is
    refused with a ``LimitError`` before the memory is spent.
    """

    up_axis: str | None = None
    meters_per_unit: float | None = None
    include_hidden: bool = False
    merge_groups: bool = False
    max_input_bytes: int = DEFAULT_MAX_INPUT_BYTES

    def __post_init__(self) -> None:
        if self.up_axis is not None and (
            not isinstance(self.up_axis, str) or self.up_axis.upper() not in ("Y", "Z")
        ):
            raise UsageError(f"AdapterOptions.up_axis (--up-axis) must be 'Y' or 'Z', not "
                             f"{self.up_axis!r}")  # fmt: skip
        mpu = self.meters_per_unit
        if mpu is not None and (
            isinstance(mpu, bool) or not isinstance(mpu, Real) or not 0 < mpu < math.inf
        ):
            raise UsageError(f"AdapterOptions.meters_per_unit (--units) must be a positive "
                             f"number, not {mpu!r}")  # fmt: skip
        for name in ("include_hidden", "merge_groups"):
            if not isinstance(getattr(self, name), bool):
                raise UsageError(f"AdapterOptions.{name} must be True or False, not "
                                 f"{getattr(self, name)!r}")  # fmt: skip
        mib = self.max_input_bytes
        if isinstance(mib, bool) or not isinstance(mib, int) or mib < 1:
            raise UsageError(f"AdapterOptions.max_input_bytes (--max-input-bytes) must be a "
                             f"whole number of bytes of at least 1, not {mib!r}")  # fmt: skip
