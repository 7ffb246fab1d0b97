"""The shipped cases and the case runner, end to end through the CLI (in-process,
so every test shares one Taichi runtime)."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml
from PIL import Image

from tidem import backend, cli
from tidem.cases import builtin_cases, generate_packing, load_case, resolve_case_path
from tidem.generate import write_xyzr
from tidem.io import latest_checkpoint, load_checkpoint, read_history, snapshot_frame

# the settle cases; the lab cases (a test: section) run in test_lab_cases.py
CASES = [name for name in builtin_cases()
         if not {"test", "slope", "shaking"} & set(load_case(name))]   # general cases only


def run(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """Every built-in case once with --smoke; the runs are shared by several tests."""
    results = {}
    for name in CASES:
        out = tmp_path_factory.mktemp(name)
        results[name] = (cli.main(["run", name, "--smoke", "--out", str(out)]), out)
    return results


def by_id(state, key):
    """A per-particle checkpoint array in particle-id order (storage is in cell order)."""
    values = state[key]
    if "pid" not in state:
        return values
    ordered = np.empty_like(values)
    ordered[state["pid"]] = values
    return ordered


def test_the_package_ships_both_settle_cases():
    assert {"settle_2d", "settle_3d"} <= set(CASES)


@pytest.mark.parametrize("name", CASES)
def test_smoke_run_writes_every_output(smoke, name):
    code, out = smoke[name]
    assert code == 0
    case = load_case(name, smoke=True)
    steps, every = case["run"]["steps"], case["run"]["history_every"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["case"] == name and summary["dim"] == case["dim"]
    assert summary["n_particles"] == case["particles"]["generator"]["count"]
    assert summary["steps"] == steps
    assert summary["simulated_time"] == pytest.approx(steps * summary["dt"])
    assert 0 < summary["dt"] < summary["critical_dt"]
    assert summary["particle_steps_per_s"] > 0 and summary["n_out_of_domain"] == 0
    # the budget closes: what gravity put in is in motion, springs or dissipated (to
    # within the engine's first-order bookkeeping of dashpot work at dt_safety 0.2)
    assert summary["energy_balance_error"] < 0.05
    assert summary["base_wall"] == ("ymin" if case["dim"] == 2 else "zmin")

    history = read_history(out / "history.csv")
    assert history["step"].tolist() == list(range(0, steps + 1, every))
    floor = "wall_ymin_fy" if case["dim"] == 2 else "wall_zmin_fz"
    assert floor in history and history[floor][0] == 0.0
    assert history["gravity_work"][-1] > 0 and history["kinetic"][-1] > 0
    assert np.all(np.diff(history["time"]) > 0)

    snaps = sorted(p.name for p in (out / "snapshots").glob("*.png"))
    expected = [f"snap_{s:08d}" for s in range(0, steps + 1, case["run"]["snapshot_every"])]
    suffixes = [".png"] if case["dim"] == 2 else [".png", "_slice.png"]
    assert snaps == sorted(f"{s}{x}" for s in expected for x in suffixes)
    # particles are drawn inside the plot area of every snapshot
    lo, hi = np.array(case["domain"]["lo"]), np.array(case["domain"]["hi"])
    view = [0, 1] if case["dim"] == 2 else [0, 2]
    frame = snapshot_frame(lo[view], hi[view])
    for name_ in snaps:
        with Image.open(out / "snapshots" / name_) as image:
            assert image.format == "PNG" and image.size == frame.image_size
            area = np.asarray(image.convert("RGB"))[frame.top:frame.top + frame.height,
                                                    frame.left:frame.left + frame.width]
            assert (area.min(axis=2) < 200).mean() > 0.01, name_
    with Image.open(out / "energy.png") as image:
        assert image.format == "PNG" and min(image.size) > 100

    last = latest_checkpoint(out / "checkpoints")
    state, meta = load_checkpoint(last)
    assert meta["step"] == steps and len(state["x"]) == summary["n_particles"]
    resolved = yaml.safe_load((out / "case.resolved.yaml").read_text())
    assert resolved["run"]["steps"] == steps and load_case(resolved) == resolved


def test_resume_ends_in_the_state_of_an_uninterrupted_run(smoke, tmp_path, capsys):
    _, full = smoke["settle_2d"]
    part = tmp_path / "part"
    # output-only overrides: the physics and the output intervals match the full run
    sets = ["--set", "run.vtk=true", "--set", "run.snapshot_field=contacts"]
    code, _, _ = run(["run", "settle_2d", "--smoke", "--out", str(part), "--steps", "2000"] + sets, capsys)
    assert code == 0 and latest_checkpoint(part / "checkpoints").name == "checkpoint_0000002000.npz"
    code, stdout, _ = run(["run", "settle_2d", "--smoke", "--out", str(part), "--resume"] + sets, capsys)
    assert code == 0 and "4000 steps" in stdout

    a, _ = load_checkpoint(latest_checkpoint(full / "checkpoints"))
    b, meta = load_checkpoint(latest_checkpoint(part / "checkpoints"))
    assert meta["step"] == 4000 and meta["case"]["run"]["vtk"] is True
    assert json.loads((part / "summary.json").read_text())["resumed_from_step"] == 2000
    # the history was cut at the checkpoint and continued, without repeated steps
    assert read_history(part / "history.csv")["step"].tolist() == \
        read_history(full / "history.csv")["step"].tolist()
    # --set reached the run: a VTK series over both parts, snapshots coloured by contacts
    pvd = (part / "vtk" / "particles.pvd").read_text()
    assert [f"particles_{s:010d}.vtp" in pvd for s in (0, 2000, 4000)] == [True] * 3
    assert (part / "vtk" / "walls.pvd").is_file()
    if backend.arch() != "cpu":
        pytest.skip("GPU atomics sum in no fixed order: runs agree only statistically")
    for key in ("x", "v", "w", "radius"):
        assert np.array_equal(by_id(a, key), by_id(b, key)), key


def test_validate_reports_a_misspelt_key_on_one_line(tmp_path, capsys):
    text = load_case_text("settle_2d").replace("friction: 0.5", "frictoin: 0.5")
    path = tmp_path / "typo.yaml"
    path.write_text(text)
    code, stdout, stderr = run(["validate", str(path)], capsys)
    assert code == 2 and stdout == ""
    assert stderr.count("\n") == 1 and stderr.startswith("tidem: error: case error in ")
    assert "materials[0].frictoin: unknown key" in stderr and "did you mean 'friction'?" in stderr


def test_validate_applies_set_overrides(capsys):
    code, stdout, _ = run(["validate", "settle_3d", "--set", "run.steps=1234", "--set", "run.time=null",
                           "--set", "particles.generator.count=777"], capsys)
    assert code == 0
    assert stdout == "ok: settle_3d (3D, random_box with 777 particles, 1 material(s), 1 wall(s), 1234 steps)\n"
    code, _, stderr = run(["validate", "settle_3d", "--set", "materials[0].friction=-1"], capsys)
    assert code == 2 and "materials[0].friction: -1 is out of range" in stderr


def test_user_errors_are_one_line_with_exit_code_2(tmp_path, capsys):
    for argv, fragment in [
        (["run", "no_such_case", "--out", str(tmp_path)], "no case file 'no_such_case'"),
        (["run", "settle_2d"], "the following arguments are required: --out"),
        (["run", "settle_2d", "--out", str(tmp_path / "empty"), "--resume"], "no checkpoint in"),
        (["validate", "settle_2d", "--set", "run.stpes=5"], "run.stpes: unknown key"),
    ]:
        code, _, stderr = run(argv, capsys)
        assert code == 2, argv
        assert stderr.startswith("tidem: error: ") and stderr.count("\n") == 1 and fragment in stderr


BLOWUP = """\
name: blowup
dim: 2
domain: {lo: [0, 0], hi: [0.1, 0.1]}
materials: [{name: sand, density: 2650, kn: 5.0e5, restitution: 0.4}]
walls: [{type: box, lo: [0, 0], hi: [0.1, 0.1]}]
particles: {generator: {type: file, path: packing.txt}}
run: {steps: 50}
"""


def test_nan_blow_up_names_step_and_particle_and_saves_the_state(tmp_path, capsys):
    # two disks at the same centre (a duplicated line in a packing file): normal 0/0
    x = np.array([[0.02, 0.02], [0.02, 0.02], [0.05, 0.02], [0.08, 0.02]])
    write_xyzr(tmp_path / "packing.txt", x, np.full(4, 0.004))
    (tmp_path / "blowup.yaml").write_text(BLOWUP)
    out = tmp_path / "out"
    code, _, stderr = run(["run", str(tmp_path / "blowup.yaml"), "--out", str(out)], capsys)
    assert code == 3 and stderr.count("\n") == 1
    match = re.match(r"tidem: error: step (\d+): particle (\d+) at .* became NaN", stderr)
    assert match, stderr
    step, particle = int(match.group(1)), int(match.group(2))
    assert particle in (0, 1) and "checkpoint_error.npz" in stderr
    state, meta = load_checkpoint(out / "checkpoints" / "checkpoint_error.npz")
    assert meta["step"] == step and "NaN" in meta["error"]
    assert np.isnan(by_id(state, "x")[particle]).any()


def test_radius_expansion_grows_the_packing_to_its_target(tmp_path, capsys):
    # a target porosity denser than random insertion reaches: placed small, then grown
    overrides = ["particles.generator.count=null", "particles.generator.porosity=0.57",
                 "particles.generator.hi=[0.03, 0.03]", "particles.generator.lo=[0, 0]"]
    case = load_case("settle_2d", overrides, smoke=True)
    packing = generate_packing(case)
    assert 1.0 < packing.radius_expansion < 1.05
    out = tmp_path / "grow"
    code, _, _ = run(["run", "settle_2d", "--smoke", "--out", str(out), "--steps", "100"]
                     + [a for o in overrides for a in ("--set", o)], capsys)
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["radius_expansion"] == pytest.approx(packing.radius_expansion)
    assert summary["steps"] == 300 + 100      # one increment, relaxed, then the run
    state, _ = load_checkpoint(latest_checkpoint(out / "checkpoints"))
    np.testing.assert_allclose(np.sort(state["radius"]), np.sort(packing.target_radii), rtol=1e-12)
    assert summary["energy_balance_error"] < 0.05


def load_case_text(name):
    return resolve_case_path(name).read_text()


def test_info_bench_and_python_dash_m(capsys):
    code, stdout, _ = run(["info"], capsys)
    assert code == 0 and json.loads(stdout)["arch"] == backend.arch()
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["bench", "--help"])
    assert exit_info.value.code == 0 and "tidem bench" in capsys.readouterr().out
    done = subprocess.run([sys.executable, "-m", "tidem", "validate", "settle_2d", "--smoke"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0 and done.stdout.startswith("ok: settle_2d (2D, random_box with 300 ")


def test_negative_radius_is_a_one_line_error_naming_the_key(capsys):
    code, _, stderr = run(["validate", "settle_2d", "--set", "particles.generator.psd.rmin=-0.001"],
                          capsys)
    assert code == 2 and stderr.count("\n") == 1
    assert "particles.generator.psd.rmin" in stderr and "out of range" in stderr


def test_time_step_above_the_critical_one_is_refused_on_one_line(tmp_path, capsys):
    code, _, stderr = run(["run", "settle_2d", "--smoke", "--out", str(tmp_path),
                           "--set", "engine.dt=0.01"], capsys)
    assert code in (2, 3) and stderr.count("\n") == 1
    assert "engine.dt = 0.01 s exceeds the critical time step" in stderr


def test_negative_radius_from_python_names_the_particle():
    import tidem

    w = tidem.World(dim=2, domain=((0, 0), (1, 1)))
    w.add_material("sand", density=2650, kn=1e5)
    with pytest.raises(ValueError, match=r"^particle 1: radius must be > 0, got -0.001$"):
        w.add_particles([[0.1, 0.1], [0.2, 0.2]], [0.01, -0.001])
    w.destroy()
