"""Checks of a rig: USD's own validators plus what a DCC needs of a skeleton that they miss.

USD reads an ill-formed joint token (``hair_root/1_mat1_0``) as an empty path with a warning, so
``UsdSkel.Topology`` over the parsed paths can pass while Blender imports an armature with no
bones; :func:`joint_errors` therefore checks the tokens as written, and the writer runs it
before anything is authored.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pxr import Sdf, Usd, UsdSkel, UsdValidation

# Validators that judge packaging of .usdz files, not rigs.
_SKIP = ("usdUtilsValidators:UsdzPackageValidator", "usdUtilsValidators:RootPackageValidator")


def usd_errors(stage: Usd.Stage) -> list[str]:
    """Messages of errors (not warnings) from every registered ``UsdValidation`` validator."""
    reg = UsdValidation.ValidationRegistry()
    validators = [v for v in reg.GetOrLoadAllValidators() if v.GetMetadata().name not in _SKIP]
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    return [
        e.GetErrorAsString()
        for e in errors
        if not e.HasNoError() and e.GetType() == UsdValidation.ValidationErrorType.Error
    ]


def joint_errors(joints: Sequence[str], first: int = 0, *, shortcut: bool = True) -> list[str]:
    """What is wrong with a Skeleton's ``joints`` tokens (empty list: nothing); with ``first``,
    only what is wrong with the joints from there on (the ones a rig appended to a character's
    skeleton), each still checked against all before it.

    Every token must parse as a relative prim path whose elements are identifiers (no ``.``,
    ``..``, properties or variants), in canonical spelling; its parent (the token less its last
    element) must be a joint that comes earlier; tokens and leaf names must be unique (Blender
    names bones and vertex groups by the leaf); and ``UsdSkel.Topology`` must validate.

    A token that is one identifier more than a token already found a canonical relative prim
    path is one too, so a chain's joints (each its parent's token and a leaf) skip USD's path
    parser, which costs far more (20 ms for 500 joints); ``shortcut=False`` parses every token.
    """
    out: list[str] = []
    seen: dict[str, int] = {}
    leaves: dict[str, int] = {}
    paths: set[str] = set()  # tokens from ``first`` on that passed every check
    for i, token in enumerate(map(str, joints)):
        parent, _, leaf = token.rpartition("/")
        if i < first:
            seen.setdefault(token, i)
            leaves.setdefault(leaf, i)
            continue
        if not (shortcut and parent in paths and Sdf.Path.IsValidIdentifier(leaf)):
            problem = _path_problem(token)
            if problem:
                out.append(f"joint {i} {token!r} {problem}")
                continue
        if token in seen:
            out.append(f"joint {i} {token!r} repeats joint {seen[token]}")
            continue
        if parent and seen.get(parent) is None:
            out.append(f"joint {i} {token!r}: its parent {parent!r} is not an earlier joint")
        if leaf in leaves:
            out.append(f"joint {i} {token!r}: leaf name {leaf!r} repeats joint "
                       f"{leaves[leaf]} (DCCs name bones by the leaf)")  # fmt: skip
        seen[token] = i
        leaves.setdefault(leaf, i)
        paths.add(token)
    if not out:
        ok, why = UsdSkel.Topology([Sdf.Path(t) for t in map(str, joints)]).Validate()
        if not ok:
            out.append(f"UsdSkel.Topology: {why}")
    return out


def _path_problem(token: str) -> str:
    """Why ``token`` is not a canonical relative prim path of identifiers ("" when it is)."""
    ok, why = Sdf.Path.IsValidPathString(token) if token else (False, "empty token")
    if not ok or not all(Sdf.Path.IsValidIdentifier(e) for e in token.split("/")):
        return f"is not a valid relative prim path: {why or 'an element is not an identifier'}"
    path = Sdf.Path(token)
    if path.IsAbsolutePath() or not path.IsPrimPath() or str(path) != token:
        return "is not a relative prim path in canonical form"
    return ""


def skeleton_errors(stage: Usd.Stage) -> list[str]:
    """Every Skeleton's joint tokens (:func:`joint_errors`) and array sizes: ``bindTransforms``,
    ``restTransforms`` and ``jointNames`` as long as ``joints`` when authored."""
    out: list[str] = []
    pred = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    for prim in Usd.PrimRange.Stage(stage, pred):
        if not prim.IsA(UsdSkel.Skeleton):
            continue
        skel = UsdSkel.Skeleton(prim)
        where = str(prim.GetPath())
        joints = list(skel.GetJointsAttr().Get() or [])
        out.extend(f"{where}: {e}" for e in joint_errors(joints))
        for attr in (skel.GetBindTransformsAttr(), skel.GetRestTransformsAttr(),
                     skel.GetJointNamesAttr()):  # fmt: skip
            value = attr.Get() if attr.HasAuthoredValue() else None
            if value is not None and len(value) != len(joints):
                out.append(f"{where}: {attr.GetName()} has {len(value)} entries for "
                           f"{len(joints)} joints")  # fmt: skip
    return out


def skel_errors(stage: Usd.Stage) -> list[str]:
    """Joint order, array sizes, index ranges, weight sums and skinning of every bound mesh."""
    out: list[str] = skeleton_errors(stage)
    cache = UsdSkel.Cache()
    for prim in stage.Traverse():
        if not prim.IsA(UsdSkel.Root):
            continue
        cache.Populate(UsdSkel.Root(prim), Usd.PrimDefaultPredicate)
        for binding in cache.ComputeSkelBindings(UsdSkel.Root(prim), Usd.PrimDefaultPredicate):
            skel = binding.GetSkeleton()
            query = cache.GetSkelQuery(skel)
            where = str(skel.GetPath())
            if not query:
                out.append(f"{where}: skeleton query is invalid (joint order?)")
                continue
            order = [str(j) for j in query.GetJointOrder()]
            xforms = query.ComputeSkinningTransforms(Usd.TimeCode.Default())
            for target in binding.GetSkinningTargets():
                mesh = target.GetPrim()
                mp = str(mesh.GetPath())
                n = len(order)
                local = [str(j) for j in target.GetJointOrder() or ()]
                if local:  # skel:joints: the mesh's indices address this subset
                    missing = sorted(set(local) - set(order))
                    if missing:
                        out.append(f"{mp}: skel:joints names joints {where} lacks: {missing[:3]}")
                    n = len(local)
                idx = np.asarray(target.GetJointIndicesPrimvar().Get(), dtype=np.int64)
                w = np.asarray(target.GetJointWeightsPrimvar().Get(), dtype=np.float64)
                k = target.GetNumInfluencesPerComponent()
                pts = mesh.GetAttribute("points").Get()
                rigid = target.IsRigidlyDeformed()  # constant: one set for every point
                if len(idx) != len(w) or len(idx) != k * (1 if rigid else len(pts)):
                    out.append(f"{mp}: influences do not match points x elementSize")
                    continue
                if len(idx) and (idx.min() < 0 or idx.max() >= n):
                    out.append(f"{mp}: joint index out of range")
                sums = w.reshape(-1, k).sum(axis=1)
                if len(sums) and np.abs(sums - 1).max() > 1e-4:
                    out.append(f"{mp}: weights do not sum to 1 (worst {sums.min():.4f})")
                skinned = type(pts)(pts)
                if not target.ComputeSkinnedPoints(xforms, skinned, Usd.TimeCode.Default()):
                    out.append(f"{mp}: ComputeSkinnedPoints failed")
    return out


def validate(stage: Usd.Stage) -> list[str]:
    """Every error USD's validators and the UsdSkel checks above find on ``stage``."""
    return usd_errors(stage) + skel_errors(stage)
