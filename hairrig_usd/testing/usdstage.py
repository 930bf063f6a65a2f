"""Write synthetic hair (:class:`SynthHair`, :class:`RealisticHair`) to a USD stage, for tests
and benchmarks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from hairrig_usd.testing.realistic import RealisticHair
from hairrig_usd.testing.synth import SynthHair


def _mesh(stage: Usd.Stage, path: str, points, counts, indices) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    pts = np.ascontiguousarray(points, dtype=np.float32)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.asarray(counts, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(indices, dtype=np.int32)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
    return mesh


def write_stage(
    path: str | Path,
    hair: SynthHair,
    *,
    split: bool = False,
    root: str = "/Hair",
    mesh_name: str = "hair",
    strand_name: str = "strand_{:03d}",
    with_head: bool = False,
) -> Path:
    """Write ``hair`` as a ``.usda`` (or any USD format by suffix) and return the path.

    Parameters
    ----------
    split : one Mesh per strand (``strand_name.format(i)``, cap included) instead of one merged
        Mesh ``mesh_name``; a split strand's points are only its own (indices renumbered).
    root : the Xform holding the meshes; it is the default prim.
    with_head : also write a head sphere Mesh at ``/Body/head``, outside ``root`` (a body mesh
        the hair selection must leave alone).

    The stage's ``upAxis`` comes from ``hair.up_axis`` and ``metersPerUnit`` from
    ``hair.meters_per_unit``; points are authored as given (world space, identity transforms).
    """
    path = Path(path)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if hair.up_axis == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, float(hair.meters_per_unit))
    top = Sdf.Path(root)
    for prefix in top.GetPrefixes():
        UsdGeom.Xform.Define(stage, prefix)
    stage.SetDefaultPrim(stage.GetPrimAtPath(top.GetPrefixes()[0]))
    if not split:
        _mesh(
            stage, str(top.AppendChild(mesh_name)), hair.points, hair.face_counts, hair.face_indices
        )
    else:
        for i, s in enumerate(hair.strands):
            counts, indices = hair.faces_of(i)
            lo, hi = s.vertices
            _mesh(
                stage,
                str(top.AppendChild(strand_name.format(i))),
                hair.points[lo:hi],
                counts,
                indices - lo,
            )
    if with_head:
        _write_head(stage, hair)
    stage.GetRootLayer().Save()
    return path


def uv_sphere(n_lat: int, n_lon: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit sphere about the origin, poles on +-Y: points (p, 3), face vertex counts and
    indices (triangle fans at the poles, quads between ``n_lat - 1`` rings of ``n_lon``)."""
    th = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]
    ph = np.arange(n_lon) * (2 * np.pi / n_lon)
    st = np.sin(th)[:, None]
    ring = np.stack(
        [st * np.cos(ph)[None], np.repeat(np.cos(th)[:, None], n_lon, 1), st * np.sin(ph)[None]],
        axis=-1,
    ).reshape(-1, 3)
    unit = np.concatenate([[[0.0, 1.0, 0.0]], ring, [[0.0, -1.0, 0.0]]])
    j = np.arange(n_lon)
    k = (j + 1) % n_lon
    faces = [np.stack([np.zeros(n_lon, int), 1 + k, 1 + j], 1)]
    for r in range(n_lat - 2):
        a, b = 1 + r * n_lon, 1 + (r + 1) * n_lon
        faces.append(np.stack([a + j, a + k, b + k, b + j], 1))
    last = len(unit) - 1
    faces.append(np.stack([last - n_lon + j, last - n_lon + k, np.full(n_lon, last)], 1))
    counts = np.concatenate([np.full(len(f), f.shape[1]) for f in faces])
    return unit, counts, np.concatenate([f.ravel() for f in faces])


def _write_head(stage: Usd.Stage, hair: SynthHair) -> None:
    UsdGeom.Xform.Define(stage, "/Body")
    unit, counts, indices = uv_sphere(12, 24)
    if hair.up_axis == "Z":
        unit = unit[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
    pts = hair.head_center + 0.97 * hair.head_radius * unit
    _mesh(stage, "/Body/head", pts, counts, indices)


def write_realistic_stage(path: str | Path, hair: RealisticHair, *, root: str = "/Hair") -> Path:
    """Write a :class:`RealisticHair` as one Mesh per prim under ``root`` (the default prim).

    Each mesh holds its own points (indices renumbered); ``primvars:st`` is authored as an
    indexed faceVarying ``texCoord2f[]`` (as the adapters write it) when the hair has UVs.
    ``upAxis`` and ``metersPerUnit`` come from the hair's space. Returns the path.
    """
    path = Path(path)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if hair.up_axis == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, float(hair.meters_per_unit))
    top = Sdf.Path(root)
    for prefix in top.GetPrefixes():
        UsdGeom.Xform.Define(stage, prefix)
    stage.SetDefaultPrim(stage.GetPrimAtPath(top.GetPrefixes()[0]))
    tri = hair.triangles()
    for p in hair.prims:
        (v0, v1), (f0, f1) = p.vertices, p.faces
        mesh = _mesh(
            stage,
            str(top.AppendChild(p.name)),
            hair.points[v0:v1],
            hair.face_counts[f0:f1],
            tri[f0:f1].reshape(-1) - v0,
        )
        if hair.st is not None:
            uv = hair.st[3 * f0 : 3 * f1]
            vals, inv = np.unique(np.round(uv, 7), axis=0, return_inverse=True)
            pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
                "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
            )
            pv.Set(Vt.Vec2fArray.FromNumpy(np.ascontiguousarray(vals, dtype=np.float32)))
            pv.SetIndices(Vt.IntArray.FromNumpy(np.asarray(inv.reshape(-1), np.int32)))
    stage.GetRootLayer().Save()
    return path
