"""The sign catalogue: codes, ARTS v2 frequencies, sizes, lookups."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from signhunter.errors import ConfigError
from signhunter.synth import catalogue as cat
from signhunter.synth.drawing import SHAPE_NAMES
from signhunter.synth.faces import LAYOUTS
from signhunter.synth.symbols import SYMBOLS

# ../shared/data beside the repository (the team's shared data folder)
ARTS_JSON = Path(__file__).resolve().parents[3] / "shared" / "data" / "arts-v2-classes.json"
INCH = 0.0254


@pytest.fixture(scope="module")
def arts_counts() -> dict[str, int]:
    if not ARTS_JSON.exists():  # the package data is the copy we ship
        return cat.arts_v2_counts()
    return json.loads(ARTS_JSON.read_text())["counts"]


def test_at_least_60_unique_codes_in_fixed_order():
    codes = cat.class_codes()
    assert len(codes) >= 60
    assert len(set(codes)) == len(codes)
    assert codes == [c.code for c in cat.catalogue()] == cat.class_codes()


def test_module_copy_of_counts_equals_the_json(arts_counts):
    assert cat.arts_v2_counts() == arts_counts
    assert sum(arts_counts.values()) == cat.ARTS_TOP50_ANNOTATIONS


def test_every_arts_class_is_present_with_its_count(arts_counts):
    for code, count in arts_counts.items():
        c = cat.get_class(code)
        assert c.weight == count
        assert c.in_arts_top50
    # the 50 ARTS classes come first, in ARTS frequency order
    assert cat.class_codes()[:50] == sorted(arts_counts, key=lambda k: -arts_counts[k])


def test_tail_follows_the_geometric_model_below_the_50th_class(arts_counts):
    tail = [c for c in cat.catalogue() if not c.in_arts_top50]
    assert len(tail) >= 10
    w = [c.weight for c in tail]
    assert max(w) < min(arts_counts.values())  # 204, the 50th class
    assert min(w) >= 10
    assert w == sorted(w, reverse=True)
    m = cat.TAIL_MODEL
    q = m.ratio
    n = m.last_rank - m.first_rank + 1  # 121 unlisted classes
    assert n == cat.ARTS_UNLISTED_CLASSES
    # the model's 121 counts sum to the unlisted annotations: 35,979 - 27,007
    assert m.first_count * (1 - q**n) / (1 - q) == pytest.approx(35979 - 27007, rel=1e-9)
    assert w[0] == round(m.first_count) and w[-1] == round(m.count(m.last_rank))


def test_weights_are_normalised_and_heavy_tailed():
    w = cat.class_weights()
    assert w.dtype == np.float64 and w.shape == (len(cat.catalogue()),)
    assert w.sum() == pytest.approx(1.0)
    top = w.max()
    assert top == pytest.approx(2423 / sum(c.weight for c in cat.catalogue()))
    assert top / w.min() > 100  # D10-2's 2423 against the tail's last count (16)
    k = 10
    assert np.sort(w)[::-1][:k].sum() > 3 * k / len(w)  # top 10 hold > 3x a uniform share


def test_sizes_are_mutcd_plausible():
    for c in cat.catalogue():
        assert 0.3 <= max(c.width_m, c.height_m) <= 4.0, c.code
        assert min(c.width_m, c.height_m) >= 0.15, c.code
        assert 0.5 <= c.post_height_m <= 6.0, c.code
        assert c.size_source, c.code
    # spot checks against the MUTCD tables (conventional road, inches)
    assert cat.get_class("R1-1").width_m == pytest.approx(30 * INCH, abs=1e-4)
    assert (cat.get_class("R2-140").width_m, cat.get_class("R2-140").height_m) == pytest.approx(
        (24 * INCH, 30 * INCH), abs=1e-4
    )
    assert cat.get_class("W11-2").width_m == pytest.approx(30 * INCH, abs=1e-4)
    assert cat.get_class("R1-2").height_m == pytest.approx(36 * INCH * math.sqrt(3) / 2, abs=1e-4)
    assert cat.get_class("M3-1").aspect == pytest.approx(24 / 12)


def test_fields_use_known_shapes_symbols_layouts_and_colours():
    codes = set(cat.class_codes())
    for c in cat.catalogue():
        assert c.shape in SHAPE_NAMES, c.code
        assert c.layout in LAYOUTS, c.code
        if c.layout in ("symbol", "text_symbol", "symbol_text"):
            assert c.symbol in SYMBOLS, c.code
        for col in (c.background, c.border, c.legend_colour):
            assert len(col) == 3 and all(0 <= v <= 255 for v in col)
        assert set(c.partners) <= codes, c.code


def test_speed_limit_legends_come_from_the_code():
    for code, n in (("R2-140", "40"), ("R2-125", "25"), ("R2-165", "65"), ("R2-150", "50")):
        assert cat.get_class(code).legend == f"SPEED\nLIMIT\n{n}"
    assert cat.get_class("R1-1").legend == "STOP"


def test_near_identical_families_exist_for_assemblies():
    for code in ("M3-1", "M3-2", "M3-3", "M3-4", "M6-1", "M6-3"):
        c = cat.get_class(code)
        assert (c.width_m, c.height_m, c.background) == (
            cat.get_class("M3-1" if code[:2] == "M3" else "M6-1").width_m,
            cat.get_class("M3-1" if code[:2] == "M3" else "M6-1").height_m,
            cat.get_class("M3-1").background,
        )
        assert "assembly" in c.placement
    assert len(cat.get_class("M1-4").variants) >= 3  # route numbers


def test_unknown_code_names_the_choices():
    with pytest.raises(ConfigError, match="expected one of") as err:
        cat.get_class("R99-9")
    assert "R1-1" in str(err.value)


def test_no_table_is_built_at_import():
    code = (
        "import signhunter.synth.catalogue as c, signhunter.synth.faces, "
        "signhunter.synth.distractors; print(c._table.cache_info().currsize)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "0"


def test_the_package_data_holds_every_field_a_class_needs():
    """Each row of synth/data/catalogue.json names a known shape, scheme and post height."""
    from importlib.resources import files

    doc = json.loads(files("signhunter.synth").joinpath("data/catalogue.json").read_text())
    assert set(doc["schemes"]) == set(cat.schemes())
    for row in doc["classes"]:
        assert {"code", "name", "family", "shape", "width_in", "height_in"} <= set(row)
        assert row["shape"] in cat.SHAPES and row["scheme"] in doc["schemes"], row["code"]
        assert isinstance(row.get("post", "rural"), (str, float)), row["code"]
    assert len(doc["classes"]) == len(cat.catalogue())


def test_the_road_environments_load_from_package_data():
    """synth/data/environments.json: the three environments, every field of Environment, a
    note naming the sources of each."""
    import dataclasses
    from importlib.resources import files

    from signhunter.synth.config import ENVIRONMENTS
    from signhunter.synth.roads import Environment, environments

    doc = json.loads(files("signhunter.synth").joinpath("data/environments.json").read_text())
    fields = {f.name for f in dataclasses.fields(Environment)}
    for env in doc["environments"]:
        assert set(env) - {"note"} == fields and env["note"], env["name"]
    envs = environments()
    assert tuple(envs) == ENVIRONMENTS
    assert all(e.right_edge < e.left_edge and e.strips and e.car_d for e in envs.values())
