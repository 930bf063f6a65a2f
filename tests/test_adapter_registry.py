"""Adapter registry: built-in manifest plus entry-point plugins; broken plugins are skipped."""

from __future__ import annotations

import logging
from pathlib import Path

import hairrig_adapters as ha
import pytest

from hairrig_usd.errors import InputError

PLUGIN = """
from pathlib import Path
SUFFIXES = (".hairtest", ".obj")

def load(path, options):
    import hairrig_adapters.obj as obj
    return obj.load(Path(path), options)
"""


@pytest.fixture
def fresh_registry():
    ha._registry = None
    yield
    ha._registry = None


def test_builtin_suffixes() -> None:
    assert {".obj", ".mqo", ".mqoz", ".gltf", ".glb", ".vrm"} <= set(ha.suffixes())


def test_entry_point_plugins(tmp_path: Path, monkeypatch, caplog, fresh_registry) -> None:
    (tmp_path / "hairtest_plugin.py").write_text(PLUGIN)
    dist = tmp_path / "hairtest_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: hairtest-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[hairrig_usd.adapters]\ngood = hairtest_plugin\nbroken = no_such_module_for_hairrig\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    with caplog.at_level(logging.WARNING, logger="hairrig_adapters"):
        loaders = ha.adapters()
    assert ".hairtest" in loaders
    assert loaders[".obj"].__module__ == "hairrig_adapters.obj"  # built-ins win
    assert any("broken" in r.getMessage() for r in caplog.records)
    p = tmp_path / "x.hairtest"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert ha.load(p).GetDefaultPrim().GetName() == "x"


def test_unknown_suffix_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no adapter"):
        ha.load(tmp_path / "hair.xyz")
    with pytest.raises(InputError, match="no such file"):
        ha.load(tmp_path / "hair.obj")
