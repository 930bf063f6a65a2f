"""Start-up and dependencies: what an import costs, and that every declared dependency is used.

Each check runs in a fresh interpreter (this one has pxr loaded already). The time of
``usdrig --help`` itself is measured by ``benchmarks/startup.py``, not asserted here.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("pxr", "numpy", "scipy", "triangle")


def _python(code: str) -> str:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       timeout=120, check=False)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip()


def _loaded(code: str) -> set[str]:
    show = f"import sys\nprint('loaded:' + ','.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = _python(f"{code}\n{show}").splitlines()[-1]
    return set(filter(None, out.removeprefix("loaded:").split(",")))


def test_import_hairrig_usd_loads_nothing_heavy():
    assert _loaded("import hairrig_usd\nhairrig_usd.RigParams(); hairrig_usd.HairRigError") == set()


def test_usdrig_help_loads_nothing_heavy():
    code = "from hairrig_usd.cli import build_parser\nbuild_parser().format_help()"
    assert _loaded(code) == set()


def test_a_refused_file_loads_no_phase(tmp_path):
    """A hostile or broken file is refused while it is read: the phases (scipy, Triangle) are
    never loaded for it, so a refusal costs what opening the file does."""
    from hairrig_usd.testing import bombs

    bad = bombs.glb_lying(tmp_path / "stride.glb", "stride")
    code = f"from hairrig_usd import cli\nassert cli.main([{str(bad)!r}, '-q']) == 2"
    assert _loaded(code) & {"scipy", "triangle"} == set()


def test_pipeline_runs_without_pxr():
    """``hairrig_usd.pipeline.run`` is the USD-free function the README says it is."""
    code = """
from hairrig_usd import pipeline
from hairrig_usd.testing.meshgen import hair_mesh
from hairrig_usd.testing.synth import make_hair
h = make_hair(("ribbon", "tube"), n_strands=3, seed=1)
rig = pipeline.run([hair_mesh(h.points, h.face_counts, h.face_indices)])
assert len(rig.chains) == 3, len(rig.chains)
"""
    assert "pxr" not in _loaded(code)


def test_a_stage_opened_before_registration_still_selects_hairrig_api(tmp_path):
    """A DCC opens stages before hairrig_usd is imported: USD's registry then never learns the
    schema, but the prims that apply it are still chosen (by the composed apiSchemas list)."""
    from hairrig_usd.testing.synth import make_hair
    from hairrig_usd.testing.usdstage import write_stage

    src = write_stage(tmp_path / "a.usda", make_hair(("ribbon",), n_strands=2, seed=1),
                      split=True, strand_name="piece_{:d}")  # fmt: skip
    text = src.read_text().replace('def Mesh "piece_0"', 'def Mesh "piece_0" (\n'
                                   '    prepend apiSchemas = ["HairRigAPI"]\n)', 1)  # fmt: skip
    src.write_text(text)
    code = f"""
from pxr import Usd
stage = Usd.Stage.Open({str(src)!r})  # before anything of hairrig_usd
import hairrig_usd
registered = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition("HairRigAPI") is not None
result = hairrig_usd.rig(stage, match="^$")
print(registered, result.prims)
"""
    assert _python(code).splitlines()[-1] == "False ('/Hair/piece_0',)"


def test_the_schema_is_registered_where_a_stage_is_opened(tmp_path):
    from hairrig_usd.testing.synth import make_hair
    from hairrig_usd.testing.usdstage import write_stage

    src = write_stage(tmp_path / "a.usda", make_hair(("ribbon",), n_strands=1, seed=1))
    code = f"""
from hairrig_usd.usd import read
read.open_stage({str(src)!r})
from pxr import Usd
print(Usd.SchemaRegistry().FindAppliedAPIPrimDefinition("HairRigAPI") is not None)
"""
    assert _python(code).splitlines()[-1] == "True"


# ------------------------------------------------------------------------------ dependencies

# distribution name -> the module it provides
_MODULE = {"usd-core": "pxr", "numpy": "numpy", "scipy": "scipy", "triangle": "triangle"}


def _sources(*folders: str) -> str:
    return "\n".join(
        p.read_text(encoding="utf-8") for f in folders for p in sorted((ROOT / f).rglob("*.py"))
    )


def _project() -> dict[str, list[str]]:
    """The runtime dependencies and the extras of pyproject.toml (tomllib is 3.11+; requires-python
    is 3.10): every quoted requirement of each ``name = [...]`` list."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    lists = re.findall(r"^([\w-]+) = \[(.*?)\]", text, re.M | re.S)
    return {key: re.findall(r'"([^"]+)"', body) for key, body in lists}


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~;\[ ]", requirement, maxsplit=1)[0].strip().lower()


def test_every_runtime_dependency_is_imported_by_the_library():
    """A declared dependency the code never imports is a defect (trimesh was one)."""
    code = _sources("hairrig_usd", "adapters")
    for req in _project()["dependencies"]:
        module = _MODULE.get(_name(req), _name(req))
        assert re.search(rf"^\s*(import|from) {module}\b", code, re.M), f"{req} is never imported"


def test_trimesh_is_a_test_dependency_only():
    project = _project()
    assert {"usd-core", "numpy", "scipy"} <= {_name(r) for r in project["dependencies"]}
    assert "trimesh" not in {_name(r) for r in project["dependencies"]}
    assert "trimesh" in {_name(r) for r in project["test"]}
    assert not re.search(r"^\s*(import|from) trimesh\b", _sources("hairrig_usd", "adapters"), re.M)
    assert re.search(r"^import trimesh\b", _sources("tests"), re.M)  # what the extra is for


@pytest.mark.parametrize("folder", ["hairrig_usd/stages", "hairrig_usd/geometry"])
def test_phases_import_no_pxr(folder):
    assert not re.search(r"^\s*(import|from) pxr\b", _sources(folder), re.M)
