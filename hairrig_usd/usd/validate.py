"""Checks of a written rig: USD's own validators plus the UsdSkel rules they do not cover."""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdSkel, UsdValidation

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


def skel_errors(stage: Usd.Stage) -> list[str]:
    """Joint order, array sizes, index ranges, weight sums and skinning of every bound mesh."""
    out: list[str] = []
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
            joints = list(query.GetJointOrder())
            topo = UsdSkel.Topology(joints)
            ok, why = topo.Validate()
            if not ok:
                out.append(f"{where}: {why}")
            leaves = [j.rsplit("/", 1)[-1] for j in joints]
            if len(set(leaves)) != len(leaves):
                out.append(f"{where}: joint leaf names are not unique")
            n = len(joints)
            xforms = query.ComputeSkinningTransforms(Usd.TimeCode.Default())
            for target in binding.GetSkinningTargets():
                mesh = target.GetPrim()
                mp = str(mesh.GetPath())
                idx = np.asarray(target.GetJointIndicesPrimvar().Get(), dtype=np.int64)
                w = np.asarray(target.GetJointWeightsPrimvar().Get(), dtype=np.float64)
                k = target.GetNumInfluencesPerComponent()
                pts = mesh.GetAttribute("points").Get()
                if len(idx) != len(w) or len(idx) != k * len(pts):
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
    return usd_errors(stage) + skel_errors(stage)
