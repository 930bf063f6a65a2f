"""Strands: the pieces of hair that each get one chain, with their centre lines.

A strand is a pillar, a narrow sheet (a card several belts wide) or a lone belt; what is left
(closed rings, scraps shorter than the length threshold) rides rigidly on the hair root joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..types import Belt, Belts, Pillars, QuadMesh, StrandKind


@dataclass(frozen=True)
class Strand:
    kind: StrandKind
    belts: tuple[int, ...]
    centerline: np.ndarray  # (s, 3) float, in belt order (not yet root first)
    width: float  # across the strand (diameter of a tube, width of a card)


def belt_centerline(points: np.ndarray, belt: Belt) -> np.ndarray:
    """Centres of a belt's node edges, in strip order."""
    return points[belt.node_edges].mean(axis=1)


def _belt_width(points: np.ndarray, belt: Belt) -> float:
    e = points[belt.node_edges]
    return float(np.median(np.linalg.norm(e[:, 0] - e[:, 1], axis=1)))


def _sheet_lines(points: np.ndarray, belts: Belts, sheet: tuple[int, ...]) -> list[np.ndarray]:
    lines = [belt_centerline(points, belts.belts[b]) for b in sheet]
    # Neighbouring belts of one card may run opposite ways; align each with the first.
    ref = lines[0]
    for i in range(1, len(lines)):
        if np.linalg.norm(lines[i][0] - ref[0]) > np.linalg.norm(lines[i][-1] - ref[0]):
            lines[i] = lines[i][::-1]
    return lines


def _mean_line(lines: list[np.ndarray], samples: int) -> np.ndarray:
    """Average of polylines resampled at the same fractions of their length."""
    from ..geometry.polyline import arc_length

    at = np.linspace(0.0, 1.0, samples)
    acc = np.zeros((samples, 3))
    for line in lines:
        cum = arc_length(line)
        u = cum / cum[-1] if cum[-1] > 0 else np.linspace(0, 1, len(line))
        acc += np.stack([np.interp(at, u, line[:, k]) for k in range(3)], axis=1)
    return acc / len(lines)


def find_strands(
    quads: QuadMesh, belts: Belts, pillars: Pillars, *, sheet_max_aspect: float
) -> list[Strand]:
    """One strand per pillar, narrow sheet (or evenly spaced chains on a wide one), and belt."""
    pts = quads.points
    used = np.zeros(len(belts.belts), dtype=bool)
    out: list[Strand] = []
    for p in pillars.pillars:
        used[list(p.belts)] = True
        out.append(Strand("pillar", p.belts, np.asarray(p.centers), 2 * float(np.mean(p.radii))))
    for sheet in belts.sheets:
        if used[list(sheet)].any():
            continue
        used[list(sheet)] = True
        lines = _sheet_lines(pts, belts, sheet)
        samples = max(len(line) for line in lines)
        width = sum(_belt_width(pts, belts.belts[b]) for b in sheet)
        from ..geometry.polyline import length

        long = float(np.median([length(line) for line in lines]))
        n_chains = (
            1
            if width <= sheet_max_aspect * max(long, 1e-12)
            else max(1, int(round(width / (sheet_max_aspect * long))))
        )
        n_chains = min(n_chains, len(sheet))
        # Split the card's belts into n_chains contiguous groups, one chain along each middle.
        groups = np.array_split(np.arange(len(sheet)), n_chains)
        for g in groups:
            member = tuple(sheet[i] for i in g)
            line = _mean_line([lines[i] for i in g], samples)
            w = sum(_belt_width(pts, belts.belts[b]) for b in member)
            out.append(Strand("sheet" if len(member) > 1 else "belt", member, line, w))
    for b, belt in enumerate(belts.belts):
        if not used[b]:
            out.append(Strand("belt", (b,), belt_centerline(pts, belt), _belt_width(pts, belt)))
    return out
