"""File adapters: a model file -> an in-memory USD stage the pipeline reads like any other.

Built-in formats are listed in ``_MANIFEST`` (module per format, each with ``SUFFIXES`` and
``load(path, options) -> Usd.Stage``); third-party adapters add themselves through the entry-point
group ``hairrig_usd.adapters``, each entry point naming such a module (or any object with
``SUFFIXES`` and ``load``). A plugin that fails to import is skipped with a logged warning;
built-in suffixes win over plugins.

Every stage has the same shape (see ``_stage``):

* a root Xform named after the file stem (defaultPrim, ``displayName`` = the stem when the name
  had to change), ``upAxis`` / ``metersPerUnit`` on the layer;
* one Mesh per object (OBJ ``o``/``g`` part, MQO object or mirror half, glTF mesh node), faces as
  in the file (never triangulated), ``orientation = rightHanded``, ``subdivisionScheme = none``,
  ``st`` as an indexed faceVarying primvar;
* ASCII-safe prim names (``前髪`` -> ``u524d_9aea``), the exact name as ``displayName`` and in
  ``customData["hairrig:source"] = {"file", "object", "kind", "index", "materials", ...}``
  (the key path ``hairrig:source`` is the nested dictionary ``hairrig`` / ``source``);
* materials as ``UsdShade.Material`` prims under ``<root>/Materials`` (``displayName`` = the
  original name) bound directly or per face by ``materialBind`` GeomSubsets, and per face as the
  indexed uniform ``string[] primvars:hairrig:material`` (names to match hair by material);
* on the root: ``customData["hairrig:diagnostics"]`` (code -> message) for non-fatal findings,
  and, for a humanoid glTF/VRM, ``hairrig:headCenter`` (``Gf.Vec3d``) and ``hairrig:headBone``.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from hairrig_usd.errors import InputError
from hairrig_usd.limits import check_file_size

from ._options import AdapterOptions
from ._stage import DIAGNOSTICS_KEY, HEAD_CENTER_KEY, SOURCE_KEY, ascii_name

__all__ = [
    "DIAGNOSTICS_KEY",
    "ENTRY_POINT_GROUP",
    "HEAD_CENTER_KEY",
    "SOURCE_KEY",
    "AdapterOptions",
    "adapters",
    "ascii_name",
    "load",
    "suffixes",
]

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "hairrig_usd.adapters"
_MANIFEST = ("obj", "mqo", "gltf")

Loader = Callable[[Path, AdapterOptions], Any]
_registry: dict[str, Loader] | None = None


def _register(reg: dict[str, Loader], mod: ModuleType | Any, override: bool) -> None:
    for suf in getattr(mod, "SUFFIXES"):  # noqa: B009 - plugins are duck-typed
        suf = suf.lower() if suf.startswith(".") else "." + suf.lower()
        if override or suf not in reg:
            reg[suf] = mod.load


def adapters() -> dict[str, Loader]:
    """Loaders keyed by lower-case suffix (``".obj"``): built-ins, then entry-point plugins.

    Built-in suffixes win over plugins claiming the same suffix.
    """
    global _registry
    if _registry is not None:
        return _registry
    reg: dict[str, Loader] = {}
    for name in _MANIFEST:
        try:
            mod = importlib.import_module(f"{__name__}.{name}")
        except ImportError as e:  # an optional dependency missing: keep the others usable
            log.warning("hairrig adapter %s unavailable: %s", name, e)
            continue
        _register(reg, mod, override=True)
    # importlib.metadata costs ~20 ms to import: only when a non-USD file is read
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            _register(reg, ep.load(), override=False)
        except Exception as e:  # a broken plugin must not break the tool
            log.warning("hairrig adapter plugin %s skipped: %s", ep.name, e)
    _registry = reg
    return reg


def suffixes() -> tuple[str, ...]:
    """Suffixes :func:`load` accepts, lower case with the dot, e.g. ``(".obj", ".mqo", ...)``."""
    return tuple(adapters())


_DEFAULT = AdapterOptions()


def load(path: Path | str, options: AdapterOptions = _DEFAULT):  # -> Usd.Stage
    """Read a model file into a new in-memory ``Usd.Stage`` (anonymous root layer).

    Raises
    ------
    InputError
        The file is missing, of an unknown type, or malformed (message names the line or byte).
    LimitError
        The file (or what it inflates or declares) is over ``options.max_input_bytes``.
    """
    path = Path(path)
    loader = adapters().get(path.suffix.lower())
    if loader is None:
        raise InputError(
            f"no adapter for {path.suffix or 'files without a suffix'!r} "
            f"(known: {', '.join(suffixes())})",
            file=str(path),
        )
    if not path.is_file():
        raise InputError("no such file", file=str(path))
    check_file_size(path, options.max_input_bytes)
    return loader(path, options)
