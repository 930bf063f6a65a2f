"""Registration of the codeless ``HairRigAPI`` schema and reading its settings from a prim."""

from __future__ import annotations

from pathlib import Path

from pxr import Plug, Usd

from ..types import PrimSettings, SpringOverrides

SCHEMA_NAME = "HairRigAPI"
SKELETON_SCHEMA_NAME = "HairRigSkeletonAPI"
_registered = False


def schema_dir() -> Path:
    """The folder holding ``plugInfo.json``: installed as ``hairrig_usd.schemas``, which maps to
    the top-level ``schemas/`` folder in a checkout."""
    from .. import schemas

    return Path(schemas.__file__).resolve().parent


def register() -> None:
    """Register the schema plug-in (idempotent). Called wherever this package opens or creates a
    stage; it must run before the first stage of the process is opened, or the schema stays
    unknown to USD's registry for the life of the process (:func:`has_hairrig_api` and
    :func:`read_settings` still read it then)."""
    global _registered
    if not _registered:
        Plug.Registry().RegisterPlugins(str(schema_dir()))
        _registered = True


def has_hairrig_api(prim: Usd.Prim) -> bool:
    """Whether ``HairRigAPI`` is applied, also on a stage opened before :func:`register` ran (a
    DCC's stage): the schema registry then does not know it, but the composed list does."""
    if SCHEMA_NAME in prim.GetAppliedSchemas():
        return True
    listed = prim.GetMetadata("apiSchemas")
    return bool(listed) and SCHEMA_NAME in listed.ApplyOperations([])


def read_settings(prim: Usd.Prim) -> PrimSettings:
    """Settings authored on ``prim`` through ``HairRigAPI``; unauthored ones stay ``None``."""
    if not has_hairrig_api(prim):
        return PrimSettings()

    def authored(name: str):
        attr = prim.GetAttribute(f"hairRig:{name}")
        return attr.Get() if attr and attr.HasAuthoredValue() else None

    enabled = authored("enabled")
    max_chains = authored("maxChains")
    bone_length = authored("boneLength")
    hint = authored("rootHint")
    spring_values = [authored(n) for n in _SPRING_ATTRS]
    springs = None
    if any(v is not None for v in spring_values):
        stiff, damp, grav, gdir, radius = spring_values
        springs = SpringOverrides(
            stiffness=None if stiff is None else float(stiff),
            damping=None if damp is None else float(damp),
            gravity=None if grav is None else float(grav),
            gravity_dir=None if gdir is None else tuple(float(v) for v in gdir),
            radius=None if radius is None else float(radius),
        )
    return PrimSettings(
        enabled=True if enabled is None else bool(enabled),
        max_chains=int(max_chains) if max_chains else None,
        bone_length=float(bone_length) if bone_length else None,
        root_hint=tuple(float(v) for v in hint) if hint is not None else None,
        springs=springs,
    )


# HairRigAPI's spring attributes, in SpringOverrides' field order.
_SPRING_ATTRS = ("stiffness", "damping", "gravity", "gravityDir", "collisionRadius")
