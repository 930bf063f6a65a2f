"""Authored hair bones of real models: recall of their chains, root to tip the right way.

Skipped when ``../shared/data/real`` is absent (an error under ``HAIRRIG_REQUIRE_DATA=1``). A
generated chain covers an authored one when the authored joints lie on average within 5% of the
hair's bounding-box diagonal of it and it runs the same way (the metric of
``benchmarks/real.py``, computed here on the rig in memory).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import hairrig_usd
from benchmarks.metrics import authored_chains
from hairrig_usd.geometry import polyline
from hairrig_usd.params import ChainParams, RigParams

pytestmark = [pytest.mark.real, pytest.mark.slow]


def _recall(authored, chains, diag) -> float:
    hits = 0
    for a in authored:
        best, same = np.inf, False
        for c in chains:
            d, pos = polyline.point_segment_distance(a, c)
            if d.mean() < best:
                best, same = float(d.mean()), bool(pos[-1] > pos[0])
        hits += best <= 0.05 * diag and same
    return hits / len(authored)


def test_seedsan_recall_unbudgeted_and_with_the_authored_count(real_data):
    import hairrig_adapters

    stage = hairrig_adapters.load(
        real_data / "seedsan.hair.obj", hairrig_adapters.AdapterOptions(up_axis="Z")
    )
    authored = authored_chains(json.loads((real_data / "seedsan.hair_bones.json").read_text()))
    for budget, target in ((None, 0.9), (len(authored), 0.75)):
        params = RigParams(chains=ChainParams(max_chains=budget))
        rig = hairrig_usd.rig(stage, params=params, all_meshes=True).rig
        pts = np.concatenate([m.mesh.points for m in rig.meshes])
        diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
        chains = [c.joints for c in rig.chains]
        if budget is not None:
            assert len(chains) == budget
        assert _recall(authored, chains, diag) >= target
