"""hairrig_usd: automatic bone chains and skin weights for polygon hair, as UsdSkel layers.

Implements Watanabe & Shirai's belts-and-pillars method: the hair is cut into quad strips
(belts) along its growth direction, strips ringing a bundle merge into tubes (pillars), and each
gets one unbranched chain, root at the scalp.

Importing the package is cheap: every name below loads on first use (``rig`` and ``RigResult``
bring ``pxr``; the parameter classes are plain Python). The ``HairRigAPI`` schema is
registered wherever this package opens or creates a stage; inside a DCC whose stages were opened
before, call :func:`register_schema` first if USD's schema registry should know it (the rigger
reads the schema's attributes either way).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .errors import HairRigError

if TYPE_CHECKING:
    from .api import RigResult, rig
    from .params import (
        BeltParams,
        ChainParams,
        PillarParams,
        PreprocessParams,
        RigParams,
        WeightParams,
    )

__version__ = "0.1.0"

_PARAMS = ("BeltParams", "ChainParams", "PillarParams", "PreprocessParams", "RigParams",
           "WeightParams")  # fmt: skip
_LAZY = {"rig": ".api", "RigResult": ".api", **dict.fromkeys(_PARAMS, ".params")}
_SUBMODULES = ("api", "batch", "cli", "naming", "params", "pipeline", "stages", "types", "usd")


def register_schema() -> None:
    """Register the ``HairRigAPI`` schema with USD now (idempotent)."""
    from .usd.schema import register

    register()


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


def rig_many(inputs, out_dir, client=None, **options):
    """Rig every asset of ``inputs`` into ``out_dir``, one Dask task each (needs the ``batch``
    extra); see :func:`hairrig_usd.batch.rig_many` for the options and the failure rules."""
    from .batch import rig_many as run

    return run(inputs, out_dir, client, **options)


__all__ = [
    "BeltParams",
    "ChainParams",
    "HairRigError",
    "PillarParams",
    "PreprocessParams",
    "RigParams",
    "RigResult",
    "WeightParams",
    "__version__",
    "register_schema",
    "rig",
    "rig_many",
]
