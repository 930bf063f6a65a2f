"""Options shared by every adapter (kept apart so format modules can import it)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

from hairrig_usd.errors import UsageError


@dataclass(frozen=True)
class AdapterOptions:
    """How a file is turned into a stage.

    ``up_axis``: ``"Y"`` or ``"Z"``; None = the format's default (OBJ, MQO, glTF: Y).
    ``meters_per_unit``: None = the format's default (OBJ 1.0, MQO 0.001 i.e. millimetres,
    glTF 1.0).
    ``include_hidden``: also load objects the file marks hidden (MQO ``visible 0``).
    ``merge_groups``: OBJ ``o``/``g`` parts become one prim.
    """

    up_axis: str | None = None
    meters_per_unit: float | None = None
    include_hidden: bool = False
    merge_groups: bool = False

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
