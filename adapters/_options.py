"""Options shared by every adapter (kept apart so format modules can import it)."""

from __future__ import annotations

from dataclasses import dataclass

from hairrig_usd.errors import HairRigError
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
        if self.up_axis is not None and self.up_axis.upper() not in ("Y", "Z"):
            raise HairRigError(f"up_axis must be 'Y' or 'Z', not {self.up_axis!r}")
        if self.meters_per_unit is not None and not self.meters_per_unit > 0:
            raise HairRigError(f"meters_per_unit must be > 0, not {self.meters_per_unit!r}")
        if not (isinstance(self.max_input_bytes, int) and self.max_input_bytes >= 1):
            raise HairRigError(f"max_input_bytes must be >= 1, not {self.max_input_bytes!r}")
