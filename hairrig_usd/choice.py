"""Choosing the hair the way the asset says it, and saying why (pure numpy).

A character's file tells what its hair is in more ways than names: the materials its faces use,
the joints they are skinned to, and where they hang. Each mesh is judged on what the stage holds
(:class:`MeshFacts`, gathered by :mod:`hairrig_usd.usd.read`) and gets a :class:`Verdict`: the
faces that are hair (all, some or none) and the reasons, which ``--report`` prints.

Evidence, strongest first:

* ``--prim`` (exactly those meshes, every face), ``--all``, a prim's ``HairRigAPI``;
* not hair: hidden or guide prims, ``hairRig:enabled = false``, and things worn on the head
  (:data:`~hairrig_usd.naming.ACCESSORY_MATCH`: bands, clips, ornaments, hats, ...), by the
  prim's own names (under the default ``--match`` only: a regex the user gives is obeyed);
* the name: a mesh whose path or names match ``--match`` is hair, all of it except faces whose
  material is not hair where it has a hair material too (a clip modelled into the hair mesh);
* the material: faces of a material whose name matches ``--match`` (a body mesh's hair);
* the skin: faces skinned mostly to hair joints (:func:`hair_joints`: hair names such as
  ``J_Sec_Hair1_01`` or ``髪``, spring bones below the head, any non-facial joint hanging from
  the head), and the rest of any connected piece mostly made of them, or riding on the head
  with a few of them (a scalp cap whose bangs' tips alone are skinned to hair joints);
* the shape: a mesh riding on the head (skinned mostly to it or its hair joints) that hangs
  from it: most of its points below the head joint, reaching half the head's height below it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .naming import ACCESSORY_MATCH, DEFAULT_MATCH, END_JOINT, FACIAL_JOINT

_ACCESSORY = re.compile(ACCESSORY_MATCH, re.IGNORECASE)
_FACIAL = re.compile(FACIAL_JOINT, re.IGNORECASE)
_END = re.compile(END_JOINT, re.IGNORECASE)
_HAIR_NAME = re.compile(DEFAULT_MATCH, re.IGNORECASE)

MOSTLY = 0.5  # "mostly": more than half of a face's (or a piece's) skin weight


@dataclass(frozen=True)
class MeshFacts:
    """What the stage says about one mesh prim, for choosing its hair faces.

    ``points`` (n, 3) world (the bind pose for a skinned mesh); ``face_counts`` (m,),
    ``face_indices`` (sum,) as authored; ``materials`` names with ``face_material`` (m,) int
    into them (-1: none), or None when the mesh has no material per face; ``skin`` the mesh's
    skin on the character's skeleton, if any.
    """

    path: str
    names: tuple[str, ...]  # what --match reads: path, display name, source object name
    own_names: tuple[str, ...]  # what accessory names are read from: leaf, display, object
    points: np.ndarray
    face_counts: np.ndarray
    face_indices: np.ndarray
    materials: tuple[str, ...] = ()
    face_material: np.ndarray | None = None
    skin_indices: np.ndarray | None = None  # (n, k) into the skeleton's joints
    skin_weights: np.ndarray | None = None  # (n, k)
    api: bool = False  # HairRigAPI applied
    enabled: bool = True  # hairRig:enabled
    hidden: bool = False  # invisible or a guide

    @property
    def n_faces(self) -> int:
        return int(len(self.face_counts))


@dataclass(frozen=True)
class Verdict:
    """Which faces of a mesh are hair and why. ``faces`` (m,) bool, or None for every face."""

    path: str
    chosen: bool
    reasons: tuple[str, ...]
    faces: np.ndarray | None = None
    n_faces: int = 0
    # What chose it: "prim", "all", "api", "name", "material", "skin" or "shape" ("" if none).
    rule: str = ""

    @property
    def n_hair(self) -> int:
        if not self.chosen:
            return 0
        return self.n_faces if self.faces is None else int(np.count_nonzero(self.faces))

    def as_dict(self) -> dict:
        return {
            "prim": self.path,
            "chosen": self.chosen,
            "faces": self.n_faces,
            "hair_faces": self.n_hair,
            "rule": self.rule,
            "reasons": list(self.reasons),
        }


@dataclass(frozen=True)
class HeadInfo:
    """The character's head, for the skin and shape rules: joint flags over the skeleton's
    joints and the head joint's world position with the up axis and the head's height."""

    hair_joints: np.ndarray  # (j,) bool: joints hair hangs from (see hair_joints)
    head_joints: np.ndarray  # (j,) bool: the head joint and everything below it
    names: tuple[str, ...]  # leaf name per joint, for reasons
    position: np.ndarray  # (3,) world
    up: np.ndarray  # (3,) unit
    height: float  # from the head joint to the top of what rides on the head


def hair_joints(
    leaves: Sequence[str], parents: np.ndarray, head: int | None, springs: Sequence[int] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """``(hair, under_head)`` (j,) bool each: joints hair is skinned to, and the head with its
    descendants. A hair joint is named like hair (``J_Sec_Hair1_01``, ``髪``, not an
    accessory), or hangs from the head (a spring bone there, or any joint below it that is not
    of the face (eyes, jaw, brows ...), not an accessory and not an end nub)."""
    n = len(leaves)
    parents = np.asarray(parents, dtype=np.int64)
    under = np.zeros(n, dtype=bool)
    if head is not None:
        under[head] = True
        for j in range(head + 1, n):  # parents come before children
            p = parents[j]
            under[j] = p >= 0 and under[p]
    spring = np.zeros(n, dtype=bool)
    spring[list(springs)] = True
    hair = np.zeros(n, dtype=bool)
    for j, leaf in enumerate(leaves):
        if _ACCESSORY.search(leaf):
            continue
        if _HAIR_NAME.search(leaf):
            hair[j] = True
        elif under[j] and j != head and (spring[j] or not (_FACIAL.search(leaf) or
                                                           _END.search(leaf))):  # fmt: skip
            hair[j] = True
    if head is not None:
        hair[head] = False
    return hair, under


def head_from_skin(
    skins: Sequence[tuple[np.ndarray, np.ndarray]], leaves: Sequence[str], parents: np.ndarray
) -> int | None:
    """The joint the hair is skinned to most (``skins``: (indices, weights) of the hair's
    vertices); a joint named like hair hands it on to its first ancestor that is not."""
    n = len(leaves)
    total = np.zeros(n)
    for idx, w in skins:
        ok = (idx >= 0) & (idx < n)
        np.add.at(total, idx[ok], w[ok])
    if not total.any():
        return None
    j = int(np.argmax(total))
    while j >= 0 and _HAIR_NAME.search(leaves[j]) and parents[j] >= 0:
        j = int(parents[j])
    return j


def _faces_share(facts: MeshFacts, per_vertex: np.ndarray) -> np.ndarray:
    """(m,) mean of a per-vertex value over each face's corners."""
    counts = np.asarray(facts.face_counts, dtype=np.int64)
    if not len(counts):
        return np.zeros(0)
    sums = np.add.reduceat(per_vertex[facts.face_indices], np.r_[0, np.cumsum(counts)[:-1]])
    return np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)


def _vertex_share(facts: MeshFacts, joints: np.ndarray) -> np.ndarray:
    """(n,) each vertex's skin weight on the flagged joints."""
    idx, w = facts.skin_indices, facts.skin_weights
    ok = (idx >= 0) & (idx < len(joints))
    on = np.zeros(idx.shape, dtype=bool)
    on[ok] = joints[idx[ok]]
    return np.where(on, w, 0.0).sum(axis=1)


def pieces(facts: MeshFacts) -> np.ndarray:
    """(m,) int: the connected piece (faces sharing a vertex) of each face."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    counts = np.asarray(facts.face_counts, dtype=np.int64)
    m, n = len(counts), len(facts.points)
    if not m:
        return np.zeros(0, dtype=np.int64)
    face = np.repeat(np.arange(m), counts)
    graph = coo_matrix((np.ones(len(face)), (face, m + facts.face_indices)), shape=(m + n, m + n))
    _, labels = connected_components(graph, directed=False)
    return labels[:m]


SOME = 0.05  # a piece riding on the head with this share of hair faces is hair (a cap + bangs)


def _grow(facts: MeshFacts, faces: np.ndarray, on_head: np.ndarray) -> np.ndarray:
    """``faces`` plus every connected piece more than half made of them, or riding on the head
    (``on_head``: (m,) share of its faces' skin on the head and below) with some of them: a
    scalp cap modelled with its bangs, skinned to the head but for their tips."""
    piece = pieces(facts)
    size = np.bincount(piece).astype(float)
    hair = np.bincount(piece, weights=faces.astype(float), minlength=len(size))
    head = np.bincount(piece, weights=on_head, minlength=len(size))
    whole = (hair > MOSTLY * size) | ((head > MOSTLY * size) & (hair >= SOME * size))
    return faces | whole[piece]


def _joint_list(names: Sequence[str], flags: np.ndarray, share: np.ndarray, k: int = 3) -> str:
    picked = [names[j] for j in np.argsort(-share) if flags[j] and share[j] > 0][:k]
    more = int((flags & (share > 0)).sum()) - len(picked)
    return ", ".join(picked) + (f" and {more} more" if more > 0 else "")


def judge(
    facts: MeshFacts,
    match: re.Pattern[str],
    default_match: bool,
    head: HeadInfo | None,
) -> Verdict:
    """The verdict on one mesh by the rules of the module notes (``--prim`` and ``--all`` are
    the caller's: every face)."""
    m = facts.n_faces
    path = facts.path
    if not facts.enabled:
        return Verdict(path, False, ("hairRig:enabled is false",), n_faces=m)
    if facts.hidden:
        return Verdict(path, False, ("invisible or a guide",), n_faces=m)
    if facts.api:
        return Verdict(path, True, ("HairRigAPI applied",), n_faces=m, rule="api")
    if default_match:
        for name in facts.own_names:
            hit = _ACCESSORY.search(name)
            if hit:
                word = hit.group(0).strip("_ .-")
                return Verdict(path, False, (f"{name!r} names an accessory worn on the head "
                                             f"({word!r}), not strands",), n_faces=m)  # fmt: skip
    reasons: list[str] = []
    mats = facts.materials
    fm = facts.face_material
    mat_hair = np.array([bool(match.search(x)) and not (default_match and _ACCESSORY.search(x))
                         for x in mats], dtype=bool)  # fmt: skip
    named = next((x for x in facts.names if match.search(x)), None)
    if named is not None:
        faces = np.ones(m, dtype=bool)
        reasons.append(f"{named!r} matches --match")
        if fm is not None and mat_hair.any():
            known = fm >= 0
            other = known & ~mat_hair[np.where(known, fm, 0)]
            if other.any() and (known & ~other).any():
                left = sorted({mats[k] for k in np.unique(fm[other])})
                kept = sorted({mats[k] for k in np.flatnonzero(mat_hair)})
                faces &= ~other
                reasons.append(
                    f"{int(other.sum())} face(s) of {', '.join(map(repr, left))} left out: not "
                    f"a hair material, beside {', '.join(map(repr, kept))}"
                )
        return _verdict(path, faces, reasons, m, "name")
    faces = np.zeros(m, dtype=bool)
    rule = ""
    if fm is not None and mat_hair.any():
        known = fm >= 0
        by_mat = known & mat_hair[np.where(known, fm, 0)]
        if by_mat.any():
            names = sorted({mats[k] for k in np.unique(fm[by_mat])})
            reasons.append(f"{int(by_mat.sum())} face(s) of hair material "
                           f"{', '.join(map(repr, names))}")  # fmt: skip
            faces |= by_mat
            rule = "material"
    if head is not None and facts.skin_indices is not None and m:
        on_hair = _vertex_share(facts, head.hair_joints)
        by_skin = _faces_share(facts, on_hair) > MOSTLY
        if by_skin.any():
            on_head = _faces_share(facts, _vertex_share(facts, head.head_joints))
            grown = _grow(facts, by_skin, on_head)
            total = np.zeros(len(head.names))
            idx, w = facts.skin_indices, facts.skin_weights
            ok = (idx >= 0) & (idx < len(total))
            np.add.at(total, idx[ok], w[ok])
            reasons.append(
                f"{int(grown.sum())} face(s) skinned mostly to hair joints "
                f"({_joint_list(head.names, head.hair_joints, total)})"
                + (f", {int((grown & ~by_skin).sum())} more on the same pieces"
                   if (grown & ~by_skin).any() else "")
            )  # fmt: skip
            faces |= grown
            rule = rule or "skin"
        elif not faces.any():
            hang = _hangs(facts, head)
            if hang is not None:
                reasons.append(hang)
                faces[:] = True
                rule = "shape"
    if faces.any():
        return _verdict(path, faces, reasons, m, rule)
    why = f"no name matching --match{', no hair material' if mats else ''}"
    if head is None:
        why += ", no head joint to judge its skin by"
    elif facts.skin_indices is None:
        why += ", not skinned to the character"
    else:
        why += ", not skinned to hair joints, does not hang from the head"
    return Verdict(path, False, (why,), n_faces=m)


def _verdict(path: str, faces: np.ndarray, reasons: list[str], m: int, rule: str) -> Verdict:
    if not faces.any():
        return Verdict(path, False, (*reasons, "no face left"), n_faces=m)
    return Verdict(path, True, tuple(reasons), None if faces.all() else faces, m, rule)


def _hangs(facts: MeshFacts, head: HeadInfo) -> str | None:
    """Why a mesh riding on the head hangs from it (None if it does not)."""
    on_head = _vertex_share(facts, head.head_joints)
    if len(on_head) == 0 or float(on_head.mean()) <= MOSTLY or head.height <= 0:
        return None
    used = np.unique(facts.face_indices)
    h = (facts.points[used] - head.position) @ head.up
    below = float(-h.min())
    if np.mean(h < 0) <= MOSTLY or below < 0.5 * head.height:
        return None
    return (
        f"rides on the head and hangs from it: {100 * np.mean(h < 0):.0f}% of its points below "
        f"the head joint, reaching {below / head.height:.1f} head heights below"
    )


def head_height(facts: Sequence[MeshFacts], head_joints: np.ndarray, position: np.ndarray,
                up: np.ndarray) -> float:  # fmt: skip
    """From the head joint up to the highest point skinned mostly to the head (or what hangs
    from it): the head's height, the yardstick of the shape rule (0 when nothing rides on it)."""
    top = 0.0
    for f in facts:
        if f.skin_indices is None or not len(f.points):
            continue
        on = _vertex_share(f, head_joints) > MOSTLY
        if on.any():
            top = max(top, float(((f.points[on] - position) @ up).max()))
    return top
