"""The tidem case format: resolution rules, file loading, --smoke and --set."""

import math
import textwrap

import pytest

from tidem.io.case_schema import CASE_SCHEMA, damping_ratio_from_restitution, load_case
from tidem.io.schema import CaseError, schema_docs

CASE_3D = textwrap.dedent("""\
    name: settle_3d
    dim: 3
    seed: 1
    engine: {local_damping: 0.1}
    domain: {lo: [0, 0, 0], hi: [0.1, 0.1, 0.2]}
    materials:
      - {name: glass, density: 2500, kn: 1e5, friction: 0.3}
      - {name: steel, density: 7800, kn: 1e6, restitution: 0.5}
    walls:
      - {type: box, lo: [0, 0, 0], hi: [0.1, 0.1, 0.2], material: steel}
      - {type: cylinder, center: [0.05, 0.05, 0], radius: 0.05, axis: [0, 0, 2]}
    particles:
      generator:
        type: random_box
        count: 2000
        lo: [0, 0, 0]
        hi: [0.1, 0.1, 0.1]
        psd: {type: uniform, rmin: 1.0e-3, rmax: 2e-3}
    run: {steps: 20000, snapshot_every: 5000}
    smoke:
      run.steps: 100
      particles.generator.count: 50
      engine: {dt: 1e-6}
""")


def case_2d(**changes):
    data = {
        "name": "box_2d", "dim": 2,
        "domain": {"lo": [0, 0], "hi": [1, 1]},
        "materials": [{"name": "sand", "density": 2650, "kn": 1e6}],
        "walls": [{"type": "segment", "a": [0, 0], "b": [1, 0]}],
        "particles": {"generator": {"type": "lattice", "lo": [0, 0], "hi": [1, 0.5], "spacing": 0.1, "radius": 0.04}},
        "run": {"time": 0.5},
    }
    data.update(changes)
    return data


@pytest.fixture
def case_file(tmp_path):
    path = tmp_path / "settle.yaml"
    path.write_text(CASE_3D)
    return path


def test_full_case_resolves_defaults_and_derived_values(case_file):
    case = load_case(case_file)
    assert case["arch"] == "auto" and case["precision"] == "f64" and case["seed"] == 1
    assert case["engine"] == {"dt": "auto", "dt_safety": 0.2, "skin": "auto", "gravity": [0.0, 0.0, -9.81],
                              "local_damping": 0.1, "viscous_damping": 0.0, "track_energy": True,
                              "max_kinetic_energy": "auto"}
    glass, steel = case["materials"]
    assert glass["ks"] == glass["kn"] == 1e5 and glass["damping_ratio"] == 0.0 and glass["stiffness"] == "contact"
    assert steel["damping_ratio"] == pytest.approx(damping_ratio_from_restitution(0.5))
    box, cylinder = case["walls"]
    assert box["open"] == ["zmax"] and box["material"] == "steel"
    assert cylinder["axis"] == [0.0, 0.0, 1.0] and cylinder["material"] == "glass" and cylinder["height"] is None
    generator = case["particles"]["generator"]
    assert generator["psd"] == {"type": "uniform", "rmin": 1e-3, "rmax": 2e-3, "upscale": 1.0}
    assert generator["material"] == "glass" and case["particles"]["deposit"] == {"enabled": True}
    assert case["run"] == {"time": None, "steps": 20000, "history_every": 100, "snapshot_every": 5000,
                           "checkpoint_every": 0, "snapshot_field": "speed", "vtk": False, "progress": True}


def test_2d_case_uses_2d_gravity_and_top_face():
    case = load_case(case_2d(walls=[{"type": "box", "lo": [0, 0], "hi": [1, 1]}]))
    assert case["engine"]["gravity"] == [0.0, -9.81]
    assert case["walls"][0]["open"] == ["ymax"]
    with pytest.raises(CaseError, match=r"walls\[0\].open\[0\]: 'zmin' does not exist in a 2D case"):
        load_case(case_2d(walls=[{"type": "box", "lo": [0, 0], "hi": [1, 1], "open": ["zmin"]}]))


def test_smoke_applies_dotted_and_nested_overrides_then_set(case_file):
    case = load_case(case_file, smoke=True, overrides=["run.steps=7", "materials[1].friction=0.9"])
    assert case["run"]["steps"] == 7  # --set wins over smoke
    assert case["particles"]["generator"]["count"] == 50
    assert case["engine"]["dt"] == 1e-6 and case["engine"]["local_damping"] == 0.1
    assert case["materials"][1]["friction"] == 0.9
    assert load_case(case_file)["run"]["steps"] == 20000  # smoke only on request


def test_errors_name_the_file_and_key_path(case_file):
    with pytest.raises(CaseError) as info:
        load_case(case_file, overrides=["materials[0].frction=0.2"])
    assert str(info.value).startswith(f"case error in {case_file} at materials[0].frction: unknown key; allowed: name, density,")
    assert str(info.value).endswith("did you mean 'friction'?")
    with pytest.raises(CaseError, match=rf"in .*settle.yaml at engine.dt: expected a number or 'auto', got 'fast'"):
        load_case(case_file, overrides=["engine.dt=fast"])
    with pytest.raises(CaseError, match=r"at walls\[1\].type: 'cone' is not one of plane, box, segment, rect, cylinder"):
        load_case(case_file, overrides=["walls[1].type=cone"])


def test_yaml_syntax_and_missing_file_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nmaterials: [1, 2\n")
    with pytest.raises(CaseError, match=r"in .*bad.yaml: invalid YAML at line"):
        load_case(bad)
    with pytest.raises(CaseError, match=r"in .*nope.yaml: cannot read the case file"):
        load_case(tmp_path / "nope.yaml")


def test_psd_range_and_sieve_checks():
    def with_psd(psd):
        generator = {"type": "random_box", "porosity": 0.4, "lo": [0, 0], "hi": [1, 1], "psd": psd}
        return case_2d(particles={"generator": generator})

    with pytest.raises(CaseError, match=r"particles.generator.psd.rmin: -0.001 is out of range; allowed: > 0"):
        load_case(with_psd({"type": "uniform", "rmin": -0.001, "rmax": 0.002}))
    with pytest.raises(CaseError, match=r"psd.rmax: 0.001 must be greater than rmin 0.002"):
        load_case(with_psd({"type": "uniform", "rmin": 0.002, "rmax": 0.001}))
    with pytest.raises(CaseError, match=r"psd.passing: must end at 1"):
        load_case(with_psd({"type": "sieve", "sizes": [1e-3, 2e-3], "passing": [0.1, 0.9]}))
    with pytest.raises(CaseError, match=r"psd.D: 3 is out of range; allowed: > 0 and < 3"):
        load_case(with_psd({"type": "fractal", "dmin": 1e-3, "dmax": 2e-3, "D": 3}))
    psd = load_case(with_psd({"type": "sieve", "sizes": [1e-3, 2e-3], "passing": [0, 1], "upscale": 2}))
    assert psd["particles"]["generator"]["psd"]["upscale"] == 2.0


def test_count_or_porosity_and_time_or_steps_required():
    generator = {"type": "random_box", "lo": [0, 0], "hi": [1, 1], "psd": {"type": "mono", "radius": 0.01}}
    with pytest.raises(CaseError, match=r"at particles.generator: give one of count, porosity"):
        load_case(case_2d(particles={"generator": generator}))
    with pytest.raises(CaseError, match=r"at run: give one of time, steps"):
        load_case(case_2d(run={}))


def test_material_stiffness_and_damping_rules():
    def with_material(**material):
        return case_2d(materials=[{"name": "sand", "density": 2650, **material}])

    with pytest.raises(CaseError, match=r"materials\[0\].kn: required when stiffness is 'contact'"):
        load_case(with_material())
    with pytest.raises(CaseError, match=r"materials\[0\].modulus: required when stiffness is 'modulus'"):
        load_case(with_material(stiffness="modulus"))
    with pytest.raises(CaseError, match=r"materials\[0\].damping_ratio: conflicts with restitution"):
        load_case(with_material(kn=1e6, restitution=0.5, damping_ratio=0.1))
    material = load_case(with_material(stiffness="modulus", modulus=1e8))["materials"][0]
    assert material["kn"] is None and material["ks"] is None and material["modulus"] == 1e8


def test_material_references_and_dimension_only_variants():
    with pytest.raises(CaseError, match=r"walls\[0\].material: unknown material 'snad'; defined: sand; did you mean 'sand'\?"):
        load_case(case_2d(walls=[{"type": "segment", "a": [0, 0], "b": [1, 0], "material": "snad"}]))
    with pytest.raises(CaseError, match=r"walls\[0\].type: 'cylinder' is only available in 3D cases \(dim is 2\)"):
        load_case(case_2d(walls=[{"type": "cylinder", "center": [0, 0, 0], "radius": 1}]))
    with pytest.raises(CaseError, match=r"particles.generator.radius: 0.06 makes neighbours overlap"):
        load_case(case_2d(), overrides=["particles.generator.radius=0.06"])


def test_rect_needs_perpendicular_corners(case_file):
    rect = "walls[0]={type: rect, a: [0,0,0], b: [1,0,0], c: [2,1,0]}"
    with pytest.raises(CaseError, match=r"walls\[0\].c: a, b, c must be consecutive corners"):
        load_case(case_file, overrides=[rect])
    good = load_case(case_file, overrides=["walls[0]={type: rect, a: [0,0,0], b: [1,0,0], c: [1,1,0]}"])
    assert good["walls"][0]["velocity"] == [0.0, 0.0, 0.0]


def test_file_generator_path_is_relative_to_the_case(tmp_path):
    case_dir = tmp_path / "cases"
    case_dir.mkdir()
    path = case_dir / "from_file.yaml"
    path.write_text("name: f\ndim: 2\ndomain: {lo: [0, 0], hi: [1, 1]}\n"
                    "materials: [{name: m, density: 1, kn: 1}]\n"
                    "particles: {generator: {type: file, path: packing.txt.gz}}\nrun: {steps: 1}\n")
    assert load_case(path)["particles"]["generator"]["path"] == str(case_dir / "packing.txt.gz")


def test_restitution_conversion_limits():
    assert damping_ratio_from_restitution(1.0) == 0.0
    zeta = damping_ratio_from_restitution(0.5)
    # Round trip through the analytic restitution of a damped linear oscillator.
    assert math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)) == pytest.approx(0.5)


def test_case_docs_cover_the_format():
    docs = schema_docs(CASE_SCHEMA)
    for key in ("`engine.dt_safety`", "`materials[].damping_ratio`", "`walls[type=cylinder].radius`",
                "`particles.generator[type=random_box].psd[type=fractal].D`", "`run.snapshot_field`", "`smoke`"):
        assert key in docs


def test_case_paths_resolve_against_the_case_folder_only_when_the_file_is_there(tmp_path):
    from tidem.io.case_schema import resolve_case_path

    (tmp_path / "curves.csv").write_text("x\n")
    assert resolve_case_path("curves.csv", tmp_path) == str(tmp_path / "curves.csv")
    # not beside the case: a path relative to the working folder (a --set value)
    assert resolve_case_path("out/chain/curves.csv", tmp_path) == "out/chain/curves.csv"
    assert resolve_case_path(str(tmp_path / "a.csv"), tmp_path / "x") == str(tmp_path / "a.csv")
    assert resolve_case_path(None, tmp_path) is None
