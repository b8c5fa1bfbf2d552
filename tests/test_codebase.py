"""The codebase keeps its own promises: imports point down the layers (lazy imports inside
functions included), documentation cited by the code lives in the repo, every packed array
has one named layout, and every numeric input has a physical range."""

import ast
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parent.parent
PKG = ROOT / "taichi_wear"

# geometry -> stiffness -> wear laws -> dynamics -> coupled loop -> campaign -> updating -> CLI, over the
# utilities every layer may use (errors, limits, named layouts, the Taichi backend, file I/O)
LAYERS = [
    {"taichi_wear", "taichi_wear.errors", "taichi_wear.limits", "taichi_wear.layouts", "taichi_wear.backend",
     "taichi_wear.io"},
    {"taichi_wear.geometry"},
    {"taichi_wear.gearset"},
    {"taichi_wear.stiffness"},
    {"taichi_wear.wear"},
    {"taichi_wear.dynamics"},
    {"taichi_wear.coupled"},
    {"taichi_wear.campaign"},
    {"taichi_wear.updating"},
    {"taichi_wear.cli", "taichi_wear.warmup"},
]


def layer_of(module: str) -> int:
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        name = ".".join(parts[:n])
        for i, layer in enumerate(LAYERS):
            if name in layer:
                return i
    raise KeyError(module)


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_in(source: str, package: str):
    """(line, imported module) of every import of taichi_wear in ``source`` (a module of
    ``package``), at any depth: module level or lazily inside functions."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("taichi_wear"):
                    yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("taichi_wear"):
                if node.module is None:  # from . import limits: the modules imported are children
                    for a in node.names:
                        yield node.lineno, f"{target}.{a.name}"
                else:
                    yield node.lineno, target


def imports_of(path: Path):
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    return imports_in(path.read_text(), package)


def upward_imports(source: str, module: str, package: str) -> list[str]:
    here = layer_of(module)
    out = []
    for line, target in imports_in(source, package):
        try:
            there = layer_of(target)
        except KeyError:  # e.g. from taichi_wear import __version__
            there = 0
        if there > here:
            out.append(f"{module}:{line} imports {target} (layer {there} > {here})")
    return out


def test_every_import_points_down_the_layers():
    files = sorted(PKG.rglob("*.py"))
    assert len(files) > 30
    bad = []
    for path in files:
        mod = module_name(path)
        package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
        bad += upward_imports(path.read_text(), mod, package)
    assert not bad, "\n".join(bad)


def test_layer_check_catches_an_upward_import():
    """The check itself can fail: an upward import inside a function is found."""
    src = "import numpy\n\ndef f():\n    from ..coupled.loop import run_coupled\n    from . import tooth\n"
    bad = upward_imports(src, "taichi_wear.stiffness.tvms", "taichi_wear.stiffness")
    assert len(bad) == 1 and "taichi_wear.coupled.loop" in bad[0]
    assert upward_imports("from ..geometry import Mesh\n", "taichi_wear.stiffness.tvms", "taichi_wear.stiffness") == []


def test_model_docs_cited_are_in_the_repo():
    """Code and tests cite docs/model.md (a clone has it), never a file outside the repo, and
    every section they cite exists."""
    doc = (ROOT / "docs" / "model.md").read_text()
    sections = set(re.findall(r"^## (\d+)\.", doc, flags=re.M))
    assert sections >= {str(i) for i in range(1, 10)}
    for path in list(PKG.rglob("*.py")) + list((ROOT / "tests").rglob("*.py")) + list(PKG.rglob("*.toml")):
        if path.name == "test_codebase.py":
            continue
        text = path.read_text()
        for m in re.finditer(r"(\S*)model\.md", text):
            assert m.group(1).endswith("docs/"), f"{path.relative_to(ROOT)} cites {m.group(0)}"
        for m in re.finditer(r"docs/model\.md,? section (\d+)", text):
            assert m.group(1) in sections, f"{path.relative_to(ROOT)} cites missing section {m.group(1)}"
    for name in ("outputs.md", "performance.md"):
        assert (ROOT / "docs" / name).stat().st_size > 1000


def test_layouts_pack_by_name():
    from taichi_wear.layouts import SampleParam

    a = SampleParam.pack(torque=[1.0, 2.0], speed=3.0, mu=0.1, inv_v0=200.0, c_sp=5.0, c_rp=6.0)
    assert a.shape == (2, SampleParam.size())
    assert a[1, SampleParam.TORQUE] == 2.0 and a[0, SampleParam.C_RP] == 6.0
    with pytest.raises(ValueError, match="missing"):
        SampleParam.pack(torque=1.0)


def test_no_positional_packing_left():
    """The packed arrays are filled and read by layout names: no magic column numbers on the
    dynamics' parameter, mesh-info and wear-integral arrays in host code or the oracle."""
    pattern = re.compile(r"\b(par|info|minfo|wacc|integrals|W)\[[^\]]*,\s*\d+\s*\]")
    for rel in ("dynamics/simulate.py", "dynamics/reference.py", "dynamics/bench.py", "coupled/loop.py", "wear/archard.py",
                "wear/kernels.py", "dynamics/kernels.py"):
        text = (PKG / rel).read_text()
        assert not pattern.search(text), (rel, pattern.search(text).group(0))


def test_rk4_tableau_identities():
    from taichi_wear.dynamics.rk4 import RK4

    b = np.array(RK4.b)
    c = np.array(RK4.c)
    assert b.sum() == pytest.approx(1.0, abs=1e-15)  # order 1
    assert (b * c).sum() == pytest.approx(1 / 2, abs=1e-15)  # order 2
    assert (b * c**2).sum() == pytest.approx(1 / 3, abs=1e-15)  # order 3 (one of two conditions)
    assert (b * c**3).sum() == pytest.approx(1 / 4, abs=1e-15)  # order 4 (one of four)
    assert RK4.order == 4 and RK4.stages == 4


SPEC_KEYS_WITH_RANGES = [
    ("simulation.max_increment_m", 1e300), ("simulation.max_increment_m", 1e-12), ("life.cycle_limit", 1e300),
    ("life.wear_limit_m", 1.0), ("simulation.settle_periods", 10**9), ("simulation.record_periods", 0),
    ("life.dte_std_growth", 1e9),
]


@pytest.mark.parametrize("key,value", SPEC_KEYS_WITH_RANGES)
def test_out_of_range_spec_values_refused(key, value):
    from taichi_wear.campaign.spec import parse_spec
    from taichi_wear.errors import SpecError

    data = {"name": "r", "samples": 4, "seed": 1, "life": {"wear_limit_m": 8e-6}}
    section, field = key.split(".")
    data.setdefault(section, {})[field] = value
    with pytest.raises(SpecError) as exc:
        parse_spec(data)
    assert exc.value.key == key and "outside" in exc.value.reason


@pytest.mark.parametrize("override", ["module_m=2.0", "operating.input_torque_Nm=1e12", "face_width_m=20",
                                      "mesh.wear_coefficient_m2_per_N=1e-5", "material.youngs_modulus_Pa=207"])
def test_out_of_range_gearset_values_refused(override):
    from taichi_wear.errors import SpecError
    from taichi_wear.gearset import load_gearset

    with pytest.raises(SpecError) as exc:
        load_gearset("chen2023", [override])
    assert exc.value.key == override.split("=")[0] and "outside" in exc.value.reason


def test_drawn_values_outside_the_range_refused():
    from taichi_wear.campaign.spec import parse_spec
    from taichi_wear.errors import SpecError

    # a normal friction coefficient of std 0.5 draws negative values among 64 samples
    data = {"name": "r", "samples": 64, "seed": 1, "life": {"wear_limit_m": 8e-6},
            "inputs": {"friction_coefficient": {"distribution": "normal", "mean": 0.15, "std": 0.5}}}
    with pytest.raises(SpecError) as exc:
        parse_spec(data)
    assert exc.value.key == "inputs.friction_coefficient" and "drawn" in exc.value.reason


def test_no_global_matplotlib_backend_in_the_library():
    """Figures are matplotlib.figure.Figure objects of their own: the library never imports
    pyplot nor switches the process-wide backend (matplotlib.use), which is the caller's."""
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use" \
                    and isinstance(node.func.value, ast.Name) and node.func.value.id in ("matplotlib", "mpl"):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} calls matplotlib.use")
            bad += [f"{path.relative_to(ROOT)}:{node.lineno} imports {n}" for n in names if n.startswith("matplotlib.pyplot")]
    assert not bad, "\n".join(bad)
