"""Regenerate ``examples/hair_example.usda``: a small head of synthetic hair (ribbons, a card, tubes
with and without pointed tips), triangulated at random and split at seams as real exports are.

    python examples/make_example.py
"""

from pathlib import Path

from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage

if __name__ == "__main__":
    hair = make_hair(("ribbon", "card", "tube", "tube_tip"), n_strands=12, seed=2026, segments=10)
    out = write_stage(Path(__file__).with_name("hair_example.usda"), hair, with_head=True)
    print(out)
