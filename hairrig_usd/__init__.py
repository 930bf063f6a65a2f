"""hairrig_usd: automatic bone chains and skin weights for polygon hair, as UsdSkel layers.

Implements Watanabe & Shirai's belts-and-pillars method: the hair is cut into quad strips
(belts) along its growth direction, strips ringing a bundle merge into tubes (pillars), and each
gets one unbranched chain, root at the scalp.
"""

from __future__ import annotations

from .errors import HairRigError
from .params import (
    BeltParams,
    ChainParams,
    PillarParams,
    PreprocessParams,
    RigParams,
    WeightParams,
)
from .usd.schema import register as _register

__version__ = "0.1.0"

# The schema must be known before the first stage is opened in this process.
_register()

from .api import RigResult, rig  # noqa: E402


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
    "rig",
    "rig_many",
]
