"""The case runner's pure-numpy parts: finding cases, growth plan, measurements."""

import math

import numpy as np
import pytest

from tidem.cases import (GROWTH_MAX_FACTOR, GrowthPlan, _plane_in_box, _Wall, builtin_cases,
                         bulk_porosity, energy_balance_error, interior_porosity, load_case,
                         resolve_case_path)
from tidem.io import CaseError


def test_built_in_cases_are_found_by_bare_name():
    assert {"settle_2d", "settle_3d"} <= set(builtin_cases())
    assert resolve_case_path("settle_2d") == resolve_case_path("settle_2d.yaml")
    assert resolve_case_path("settle_2d").name == "settle_2d.yaml"
    with pytest.raises(CaseError, match=r"no case file 'settle_4d'.*built-in: .*settle_2d"):
        resolve_case_path("settle_4d")


def test_a_path_wins_over_a_built_in_name(tmp_path, monkeypatch):
    (tmp_path / "settle_2d").write_text("name: mine\n")
    monkeypatch.chdir(tmp_path)
    assert resolve_case_path("settle_2d") == tmp_path.joinpath("settle_2d").relative_to(tmp_path)


# the settle cases (lab cases, with a test: section, are checked in tests/cases/test_lab_cases.py)
SETTLE_CASES = [name for name in builtin_cases()
                if not {"test", "slope", "shaking"} & set(load_case(name))]


@pytest.mark.parametrize("name", SETTLE_CASES)
def test_built_in_cases_validate_and_their_smoke_version_is_small(name):
    full, smoke = load_case(name), load_case(name, smoke=True)
    assert full["name"] == smoke["name"] == name
    assert 2000 <= full["particles"]["generator"]["count"] <= 5000
    assert smoke["particles"]["generator"]["count"] <= 500
    assert smoke["run"]["steps"] <= 5000 and smoke["run"]["time"] is None


@pytest.mark.parametrize("name", builtin_cases())
def test_a_resolved_case_loads_to_itself(name):
    # case.resolved.yaml can be run again as it is
    resolved = load_case(name, smoke=True)
    assert load_case(resolved) == resolved


def test_growth_plan_reaches_the_factor_in_small_increments():
    assert GrowthPlan.for_factor(1.0).increments == 0 and GrowthPlan.for_factor(1.0).end == 0
    plan = GrowthPlan.for_factor(1.34)
    assert plan.increments == math.ceil(math.log(1.34) / math.log(GROWTH_MAX_FACTOR))
    assert plan.per_increment <= GROWTH_MAX_FACTOR
    assert plan.per_increment ** plan.increments == pytest.approx(1.34, rel=1e-12)
    k = plan.relax_steps
    assert [s for s in range(plan.end + 2 * k) if plan.due(s)] == [i * k for i in range(plan.increments)]
    assert plan.next_after(0) == k and plan.next_after(plan.end - 1) is None


def test_energy_balance_error_closes_the_budget():
    e = {"kinetic": 1.0, "strain": 0.5, "friction": 2.0, "dashpot": 1.0, "local_damping": 0.25,
         "viscous_damping": 0.25, "gravity_work": 4.0, "wall_work": 0.5}
    assert energy_balance_error(e, e0=0.5) == 0.0
    assert energy_balance_error(e, e0=0.0, growth_work=0.5) == 0.0
    assert energy_balance_error(e, e0=0.0) == pytest.approx(0.5 / 4.5)
    assert energy_balance_error(dict.fromkeys(e, 0.0), e0=0.0) == 0.0


def _box_case(dim, lo, hi, walls_open=("top",)):
    g = [0.0] * dim
    g[-1] = -9.81
    return {"dim": dim, "engine": {"gravity": g},
            "walls": [{"type": "box", "lo": lo, "hi": hi, "open": list(walls_open)}]}


def test_bulk_porosity_of_a_square_stack_of_disks():
    r, cols, rows = 0.05, 10, 5
    x, y = np.meshgrid(r + 2 * r * np.arange(cols), r + 2 * r * np.arange(rows))
    pos = np.column_stack([x.ravel(), y.ravel()])
    case = _box_case(2, [0.0, 0.0], [1.0, 2.0], ["ymax"])
    porosity, height = bulk_porosity(case, pos, np.full(len(pos), r))
    assert height == pytest.approx(2 * r * rows)
    assert porosity == pytest.approx(1 - math.pi / 4)
    # no floor (open at the bottom) or no gravity: not defined
    assert bulk_porosity(_box_case(2, [0, 0], [1, 2], ["ymin"]), pos, np.full(len(pos), r)) == (None, None)
    case["engine"]["gravity"] = [0.0, 0.0]
    assert bulk_porosity(case, pos, np.full(len(pos), r)) == (None, None)


def test_interior_porosity_samples_the_bed_away_from_walls_and_surface():
    r = 0.05
    x, y = np.meshgrid(r + 2 * r * np.arange(20), r + 2 * r * np.arange(30))
    pos = np.column_stack([x.ravel(), y.ravel()])
    case = _box_case(2, [0.0, 0.0], [2.0, 4.0], ["ymax"])
    assert interior_porosity(case, pos, np.full(len(pos), r)) == pytest.approx(1 - math.pi / 4, abs=2e-3)
    # a stack four disks deep leaves no room for a region two diameters from floor and top
    shallow = pos[pos[:, 1] < 8 * r]
    assert interior_porosity(case, shallow, np.full(len(shallow), r)) is None


def test_bulk_porosity_of_a_cubic_stack_of_spheres_in_a_cylinder():
    r = 0.01
    g = np.arange(-0.09, 0.1, 0.02)
    x, y, z = np.meshgrid(g, g, r + 2 * r * np.arange(3), indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    pos = pos[np.hypot(pos[:, 0], pos[:, 1]) <= 0.1 - r]
    case = {"dim": 3, "engine": {"gravity": [0, 0, -9.81]},
            "walls": [{"type": "cylinder", "center": [0, 0, 0], "axis": [0, 0, 1], "radius": 0.1}]}
    porosity, height = bulk_porosity(case, pos, np.full(len(pos), r))
    assert height == pytest.approx(6 * r)
    solid = len(pos) * 4 / 3 * math.pi * r ** 3
    assert porosity == pytest.approx(1 - solid / (math.pi * 0.1 ** 2 * 6 * r))


def test_planes_are_clipped_to_the_domain():
    square = _plane_in_box(np.array([0, 0, 0.5]), np.array([0, 0, 1.0]), np.zeros(3), np.ones(3))
    assert len(square) == 4 and np.allclose(square[:, 2], 0.5)
    assert sorted(map(tuple, square[:, :2].round(12))) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    line = _plane_in_box(np.array([0.0, 0.0]), np.array([1.0, 1.0]) / math.sqrt(2), np.array([-1.0, -1]),
                         np.array([1.0, 1]))
    assert sorted(map(tuple, line.round(12))) == [(-1, 1), (1, -1)]
    assert _plane_in_box(np.array([0, 0, 5.0]), np.array([0, 0, 1.0]), np.zeros(3), np.ones(3)) is None


def test_wall_history_columns_name_the_force_component():
    floor = _Wall(0, "zmin", "plane", np.array([0, 0, 1.0]), None, {})
    assert floor.column == "wall_zmin_fz" and floor.force_component(np.array([1.0, 2, -3])) == -3.0
    ramp = _Wall(1, "plane1", "plane", np.array([0, 0.6, 0.8]), None, {})
    assert ramp.column == "wall_plane1_fn"
    assert ramp.force_component(np.array([1.0, 1, 1])) == pytest.approx(1.4)
    drum = _Wall(2, "cylinder2", "cylinder", None, np.array([0, 0, 1.0]), {})
    assert drum.column == "wall_cylinder2_fz"
