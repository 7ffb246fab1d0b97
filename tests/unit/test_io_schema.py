"""Generic schema machinery: validation messages, defaults, docs, key paths, merging."""

import ast
from pathlib import Path

import numpy as np
import pytest

from tidem.io.schema import (
    NON_NEGATIVE, POSITIVE, REQUIRED, Any, CaseError, ListOf, Open, Param, Section, Union, Vector,
    apply_overrides, deep_merge, exactly_one_of, load_yaml, parse_key_path, parse_override,
    schema_docs, set_by_path, validate,
)

SCHEMA = Section({
    "name": Param(str, doc="case name"),
    "dim": Param(int, 3, choices=(2, 3)),
    "engine": Section({
        "dt": Param(float, "auto", bounds=POSITIVE, keywords=("auto",), unit="s", doc="time step"),
        "damping": Param(float, 0.0, bounds=(0, Open(1))),
        "gravity": Vector("dim", default=lambda ctx: [0.0] * (ctx.dim - 1) + [-9.81]),
    }),
    "materials": ListOf(Section({
        "name": Param(str),
        "density": Param(float, bounds=POSITIVE, unit="kg/m^3"),
        "friction": Param(float, 0.5, bounds=NON_NEGATIVE),
    }), min_items=1, unique="name"),
    "walls": ListOf(Union({
        "plane": Section({"point": Vector("dim"), "normal": Vector("dim")}),
        "segment": Section({"a": Vector(2), "b": Vector(2)}, dims=(2,)),
    }), default=[]),
    "run": Section({"time": Param(float, None), "steps": Param(int, None)},
                   rules=[exactly_one_of("time", "steps")]),
    "extra": Any(default={}),
})


def minimal(**changes):
    data = {"name": "t", "materials": [{"name": "sand", "density": 2650}], "run": {"steps": 10}}
    data.update(changes)
    return data


def error_of(data, schema=SCHEMA) -> str:
    with pytest.raises(CaseError) as info:
        validate(schema, data)
    return str(info.value)


def test_defaults_are_filled_including_dim_dependent_vectors():
    resolved = validate(SCHEMA, minimal(dim=2))
    assert resolved["engine"] == {"dt": "auto", "damping": 0.0, "gravity": [0.0, -9.81]}
    assert resolved["materials"][0] == {"name": "sand", "density": 2650.0, "friction": 0.5}
    assert resolved["walls"] == [] and resolved["extra"] == {}
    assert validate(SCHEMA, minimal())["engine"]["gravity"] == [0.0, 0.0, -9.81]


def test_unknown_key_names_path_allowed_keys_and_suggestion():
    data = minimal(materials=[{"name": "sand", "density": 1.0, "frction": 0.3}])
    assert error_of(data) == ("case error at materials[0].frction: unknown key; "
                              "allowed: name, density, friction; did you mean 'friction'?")


def test_unknown_key_without_close_match_has_no_suggestion():
    message = error_of(minimal(zzz=1))
    assert message.startswith("case error at zzz: unknown key; allowed: name, dim,")
    assert "did you mean" not in message


def test_wrong_type_mentions_keyword_alternative():
    assert error_of(minimal(engine={"dt": "fast"})) == "case error at engine.dt: expected a number or 'auto', got 'fast'"
    assert error_of(minimal(name=5)) == "case error at name: expected a string, got 5"
    assert error_of(minimal(engine={"damping": True})) == "case error at engine.damping: expected a number, got true"


def test_out_of_range_reports_bounds():
    assert error_of(minimal(engine={"dt": -0.001})) == "case error at engine.dt: -0.001 is out of range; allowed: > 0"
    assert error_of(minimal(engine={"damping": 1})) == "case error at engine.damping: 1 is out of range; allowed: >= 0 and < 1"


def test_choices_and_bad_discriminator():
    assert error_of(minimal(dim=4)) == "case error at dim: 4 is not one of 2, 3"
    walls = [{"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}] * 2 + [{"type": "cone"}]
    assert error_of(minimal(walls=walls)) == "case error at walls[2].type: 'cone' is not one of plane, segment"
    assert error_of(minimal(walls=[{"point": [0, 0, 0]}])) == \
        "case error at walls[0].type: required key missing; allowed: plane, segment"


def test_variant_keys_and_dimension_restriction():
    message = error_of(minimal(walls=[{"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "nrml": 1}]))
    assert message == "case error at walls[0].nrml: unknown key; allowed: type, point, normal; did you mean 'normal'?"
    message = error_of(minimal(walls=[{"type": "segment", "a": [0, 0], "b": [1, 0]}]))
    assert message == "case error at walls[0].type: 'segment' is only available in 2D cases (dim is 3)"
    wall = validate(SCHEMA, minimal(dim=2, walls=[{"type": "segment", "a": [0, 0], "b": [1, 0]}]))["walls"][0]
    assert wall == {"type": "segment", "a": [0.0, 0.0], "b": [1.0, 0.0]}


def test_missing_required_key_and_section():
    assert error_of({"materials": [], "run": {}}) == "case error at name: required key missing; expected a string"
    assert error_of(minimal(materials=[{"name": "sand"}])) == \
        "case error at materials[0].density: required key missing; expected a number"
    assert error_of(minimal(materials=[])) == "case error at materials: expected at least 1 item(s), got 0"
    assert error_of(minimal(walls=[{"type": "plane", "point": [0, 0, 0]}])) == \
        "case error at walls[0].normal: required key missing; expected a list of numbers, one per dimension"
    assert error_of({"name": "t", "run": {"steps": 1}}) == \
        "case error at materials: required key missing; expected a list"
    required_any = Section({"free": Any(default=REQUIRED)})
    assert error_of({}, required_any) == "case error at free: required key missing; expected a mapping"


def test_vector_length_and_component_errors():
    assert error_of(minimal(engine={"gravity": [0, -9.81]})) == \
        "case error at engine.gravity: expected a list of 3 numbers, got 2: [0, -9.81]"
    assert error_of(minimal(engine={"gravity": [0, "x", 1]})) == \
        "case error at engine.gravity[1]: expected a number, got 'x'"
    assert validate(SCHEMA, minimal(engine={"gravity": np.array([0, 0, -1])}))["engine"]["gravity"] == [0.0, 0.0, -1.0]


def test_rules_and_uniqueness():
    assert error_of(minimal(run={})) == "case error at run: give one of time, steps"
    assert error_of(minimal(run={"time": 1.0, "steps": 3})) == \
        "case error at run.steps: conflicts with time; give only one of time, steps"
    twice = [{"name": "a", "density": 1}, {"name": "a", "density": 2}]
    assert error_of(minimal(materials=twice)) == "case error at materials[1].name: duplicate name 'a' (also used by materials[0])"


def test_integers_accept_integral_floats_only():
    assert validate(SCHEMA, minimal(run={"steps": 1e5}))["run"]["steps"] == 100000
    assert error_of(minimal(run={"steps": 2.5})) == "case error at run.steps: expected an integer, got 2.5"


def test_case_error_survives_pickling():
    import pickle
    error = pickle.loads(pickle.dumps(CaseError("run.steps", "bad", "case.yaml")))
    assert (error.path, error.message, str(error)) == ("run.steps", "bad", "case error in case.yaml at run.steps: bad")


def test_top_level_must_be_a_mapping():
    assert error_of([1, 2]).startswith("case error: expected a mapping")


def test_schema_docs_lists_every_key_with_type_default_unit_bounds():
    docs = schema_docs(SCHEMA)
    lines = docs.splitlines()
    assert lines[0] == "| key | type | default | unit | allowed | description |"
    assert "| `engine.dt` | number or 'auto' | `auto` | s | > 0 | time step |" in lines
    assert any(line.startswith("| `materials[].density` | number | `required` | kg/m^3 | > 0 |") for line in lines)
    assert any(line.startswith("| `walls[].type` | string |") and "plane, segment" in line for line in lines)
    assert any(line.startswith("| `walls[type=segment]` | variant |") and "2D only" in line for line in lines)
    assert any(line.startswith("| `walls[type=plane].normal` | vector[dim] |") for line in lines)


def test_yaml_reads_exponent_numbers_and_rejects_duplicates():
    assert load_yaml("a: 1e5\nb: 2.5E-3\nc: 1.0e5\nd: e5") == {"a": 1e5, "b": 2.5e-3, "c": 1e5, "d": "e5"}
    with pytest.raises(CaseError, match=r"line 2, column 1: duplicate key 'a'"):
        load_yaml("a: 1\na: 2\n")
    with pytest.raises(CaseError, match="invalid YAML at line"):
        load_yaml("a: [1, 2\n")


def test_parse_key_path_forms():
    assert parse_key_path("run.steps") == ["run", "steps"]
    assert parse_key_path("materials[0].friction") == ["materials", 0, "friction"]
    assert parse_key_path("materials.0.friction") == ["materials", "0", "friction"]
    assert parse_key_path("a[1][2]") == ["a", 1, 2]
    for bad in ("", "a..b", ".a", "a[x]"):
        with pytest.raises(CaseError, match="malformed key path"):
            parse_key_path(bad)


def test_parse_override_uses_yaml_values():
    assert parse_override("run.steps=1e5") == ("run.steps", 1e5)
    assert parse_override("domain.hi=[1,2]") == ("domain.hi", [1, 2])
    assert parse_override("name=my case") == ("name", "my case")
    assert parse_override("engine.dt=auto") == ("engine.dt", "auto")
    with pytest.raises(CaseError, match="expected key.path=value"):
        parse_override("run.steps")


def test_set_by_path_creates_sections_and_indexes_lists():
    data = {"materials": [{"name": "a", "friction": 0.1}]}
    set_by_path(data, "materials[0].friction", 0.3)
    set_by_path(data, "materials.0.name", "b")
    set_by_path(data, "engine.dt", 1e-6)
    assert data == {"materials": [{"name": "b", "friction": 0.3}], "engine": {"dt": 1e-6}}
    with pytest.raises(CaseError, match=r"at materials\[2\]: index out of range; the list has 1 item"):
        set_by_path(data, "materials[2].friction", 0.3)
    with pytest.raises(CaseError, match="at engine.dt: is 1e-06, not a mapping or list"):
        set_by_path(data, "engine.dt.x", 1)


def test_apply_overrides_does_not_mutate_and_validation_catches_typos():
    data = minimal()
    changed = apply_overrides(data, ["run.steps=1e3", "materials[0].friction=0.2"])
    assert data["run"]["steps"] == 10
    resolved = validate(SCHEMA, changed)
    assert resolved["run"]["steps"] == 1000 and resolved["materials"][0]["friction"] == 0.2
    assert "unknown key" in error_of(apply_overrides(data, ["run.stpes=5"]))


def test_deep_merge_merges_nested_and_dotted_keys():
    base = {"run": {"steps": 100, "vtk": True}, "materials": [{"name": "a", "friction": 0.5}], "keep": 1}
    merged = deep_merge(base, {"run": {"steps": 5}, "materials[0].friction": 0.1, "engine.dt": 1e-3})
    assert merged == {"run": {"steps": 5, "vtk": True}, "materials": [{"name": "a", "friction": 0.1}],
                      "keep": 1, "engine": {"dt": 1e-3}}
    assert base["run"]["steps"] == 100 and base["materials"][0]["friction"] == 0.5
    assert deep_merge({"a": [1, 2]}, {"a": [3]}) == {"a": [3]}


def test_io_package_never_imports_taichi():
    package = Path(__file__).resolve().parents[2] / "tidem" / "io"
    for source in package.glob("*.py"):
        for node in ast.walk(ast.parse(source.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(name.split(".")[0] == "taichi" for name in names), source.name
