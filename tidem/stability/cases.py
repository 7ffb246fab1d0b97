"""The slope case: build the fill, carve the slope, remove the retaining lines,
cycle and judge; optionally the factor of safety by strength reduction.

:func:`run_slope_case` takes a resolved case
(:data:`tidem.io.stability_schema.SLOPE_CASE_SCHEMA`) and writes in the
output folder ``case.resolved.yaml``, ``history.csv`` (every criterion at
every evaluation, :data:`tidem.stability.criteria.HISTORY_COLUMNS`),
``fill_unbalanced.png`` (the fill, unbalanced particles in red: seed 004
Fig. 5), ``momentum_ratio.png`` (its history: Fig. 6), ``displacement.png``
(the displacement field since the release) and ``summary.json`` (the verdict
with every criterion, the material and its file, the FoS: bulk and contact, with
the table phi(mu) it used, written to ``phi_table.json`` when measured).

:func:`build_case_fill`, :func:`write_pictures` and :func:`material_of` are
shared with the dyke case (tidem.seismic.cases).
"""

from __future__ import annotations

import json
import math
import time as _time
from pathlib import Path

import numpy as np
import yaml

from .. import __version__
from .. import io as tio
from ..io import CaseError
from . import criteria as C
from .slope import FillSpec, build_fill, judge, slope_profile

__all__ = ["run_slope_case", "build_case_fill", "material_of", "write_pictures", "write_case",
           "carve_and_judge", "thresholds", "start_case", "phi_table"]


def material_of(case: dict) -> tuple[dict, dict | None]:
    """The fill's World.add_material keywords (with ``name``) and the material
    file's record (None without one): the file ``tidem calibrate`` writes
    (:mod:`tidem.calibrate.material`), its ``material:`` entry used as it is."""
    record = None
    if case["material_file"] is not None:
        from ..calibrate.material import MaterialFileError, load_material

        try:
            doc = load_material(case["material_file"])
        except MaterialFileError as exc:
            raise tio.CaseError("material_file", str(exc)) from None
        m = dict(doc["material"])
        record = {"path": doc["path"], "material": dict(m),
                  "source": (doc.get("conditions") or {}).get("case") or doc.get("source"),
                  "parameters": doc.get("parameters"), "data": doc.get("data"),
                  "tidem_version": doc.get("tidem_version")}
    else:
        m = dict(case["material"])
    m.setdefault("name", "fill")
    return tio.material_kwargs(m), record


def _contact(case: dict, record: dict | None) -> str:
    if case["contact"] is not None:
        return case["contact"]
    if record is not None:
        return str(record["material"].get("contact") or "linear")
    return case["material"]["contact"]


def build_case_fill(case: dict, arch: str | None = None, log=None, side_margin: float = 0.0,
                    prepare: bool = True):
    """The fill of a case (built, compacted, settled; not run unless ``prepare``)
    and the material record; ``side_margin``: room in the domain beyond both
    ends of the base row."""
    from ..generate import psd_from_spec

    f = case["fill"]
    material, record = material_of(case)
    try:
        psd = psd_from_spec(f["psd"])
    except ValueError as exc:
        raise CaseError("fill.psd", str(exc)) from None
    spec = FillSpec(width=f["width"], height=f["height"], psd=psd, material=material,
                    porosity=f["porosity"], base=f["base"], base_radius=f["base_radius"],
                    base_friction=f["base_friction"], runout=f["runout"],
                    back_runout=f["back_runout"], side_margin=side_margin,
                    contact=_contact(case, record),
                    local_damping=f["local_damping"], dt_safety=f["dt_safety"], seed=case["seed"],
                    arch=arch or case["arch"], settle_steps=f["settle_steps"],
                    relax_steps=f["relax_steps"], gravity=f["gravity"])
    try:
        spec.check()
    except ValueError as exc:
        raise CaseError("fill", str(exc)) from None
    return build_fill(spec, log=log, prepare=prepare), record


def thresholds(case: dict) -> C.Thresholds:
    return C.Thresholds.from_dict(case["criteria"])


def _frame(fill):
    w = fill.world
    ids = np.concatenate([fill.active_fill(), fill.base_ids])
    x, r = w.positions[ids], w.radii[ids]
    pad = 2.0 * float(r.max())
    return x, r, ids, x.min(axis=0) - pad, x.max(axis=0) + pad


def write_pictures(out: Path, fill, evaluation: dict | None, x_ref, history: dict, title: str,
                   prefix: str = "") -> list[str]:
    """The fill with its unbalanced particles (red; not without ``evaluation``),
    the momentum-ratio history and the displacement field since ``x_ref``;
    returns the file names."""
    w = fill.world
    made = []
    x, r, ids, lo, hi = _frame(fill)
    walls = [] if fill.profile is None else [np.clip(fill.profile, lo, hi)]
    unb = np.zeros(len(ids))
    if evaluation:
        judged = set(evaluation["ids"][evaluation["local"]["unbalanced"]].tolist())
        unb = np.array([1.0 if i in judged else 0.0 for i in ids])
    if evaluation is not None:
        name = f"{prefix}fill_unbalanced.png"
        tio.snapshot_2d(out / name, x, r, unb, lo, hi, cmap="coolwarm", vmin=0.0, vmax=1.0,
                        label="unbalanced (eq. 2)", walls=walls,
                        title=f"{title}: {int(unb.sum())} unbalanced")
        made.append(name)
    disp = np.linalg.norm(w.positions[ids] - x_ref[ids], axis=1)
    name = f"{prefix}displacement.png"
    tio.snapshot_2d(out / name, x, r, disp, lo, hi, cmap="plasma", label="displacement [m]",
                    walls=walls, title=f"{title}: displacement")
    made.append(name)
    if len(history.get("step", ())) > 1:
        try:
            name = f"{prefix}momentum_ratio.png"
            tio.plot_xy(out / name, history["step"],
                        {"momentum ratio": np.maximum(history["momentum_ratio"], 1e-12)},
                        xlabel="steps since release", ylabel="momentum ratio", logy=True,
                        title=f"{title}: momentum ratio (seed 004 Fig. 6)")
            made.append(name)
        except ImportError:      # matplotlib missing: the snapshots are Pillow's
            pass
    return made


def write_case(out: Path, case: dict):
    tio.atomic_write_text(out / "case.resolved.yaml",
                          "# the case as run: defaults filled, --smoke and --set applied\n"
                          + yaml.safe_dump(case, sort_keys=False, default_flow_style=None))


def carve_and_judge(case: dict, fill, profile, out: Path, th: C.Thresholds, prefix: str = ""):
    """Carve ``profile``, release the retaining lines, judge with a CSV history;
    returns the judge result and the positions at release."""
    j = case["judge"]
    fill.carve(profile)
    release = fill.release(mode=j["release"], speed=j["release_speed"])
    x_ref = fill.world.positions.copy()
    start = fill.world.step_count
    writer = tio.HistoryWriter(out / f"{prefix}history.csv", C.HISTORY_COLUMNS)
    try:
        res = judge(fill, th, max_steps=j["max_steps"], check_every=j["check_every"],
                    release=release, history=writer, min_steps=min(th.window_steps, j["max_steps"]))
    finally:
        writer.close()
    res.history["step"] = res.history["step"] - start
    return res, x_ref


def start_case(case: dict, out_dir, log=None):
    """The opening of a slope or dyke run: (log, start time, output folder,
    thresholds), with case.resolved.yaml written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_case(out, case)
    return log or (lambda _m: None), _time.perf_counter(), out, thresholds(case)


def table_path(name: str) -> Path:
    """A table phi(mu): a file, or the name of one shipped in tidem/data/stability/."""
    path = Path(name)
    builtin = Path(__file__).resolve().parent.parent / "data" / "stability" / f"{name}.json"
    return builtin if not path.is_file() and builtin.is_file() else path


def phi_table(case: dict, fill, out: Path, log=None):
    """The table phi(mu) of the strength reduction (None in contact mode without
    one): read from ``strength_reduction.phi_table`` (a file or a shipped table's
    name, :func:`table_path`), or measured (``measure``)
    by biaxial tests of the fill's material, PSD and porosity at the vertical
    stress of its mid-height, written to ``phi_table.json``."""
    from .bulk import PhiTable, biaxial_case, fill_stress, measure_phi_table

    sr, f = case["strength_reduction"], case["fill"]
    if sr["phi_table"] != "measure":
        try:
            return PhiTable.read(table_path(sr["phi_table"]), kind=sr["phi_kind"])
        except ValueError as exc:
            raise CaseError("strength_reduction.phi_table", str(exc)) from None
    if sr["mode"] == "contact":
        return None
    spec = fill.spec
    material = dict(spec.material)
    d_mean = 0.5 * sum(spec.psd.d_range)
    size = (sr["phi_sample"] * d_mean, 2.0 * sr["phi_sample"] * d_mean)
    sigma3 = fill_stress(f["height"], material["density"], f["porosity"], f["gravity"])
    lab = biaxial_case(material, f["psd"], f["porosity"], sigma3, size=size, contact=spec.contact,
                       seed=case["seed"], max_strain=sr["phi_max_strain"],
                       local_damping=f["local_damping"], dt_safety=f["dt_safety"],
                       arch=fill.world.arch)
    # the material's friction and the listed ones below it: the reduction goes down
    mu0 = float(material.get("friction", 0.5))
    frictions = [mu0] + sorted({m for m in sr["phi_frictions"] if m < mu0}, reverse=True)
    table = measure_phi_table(lab, frictions, arch=fill.world.arch, log=log)
    table.write(out / "phi_table.json")
    return table.with_kind(sr["phi_kind"])


def _table_record(table, fill, sr: dict) -> dict | None:
    """Where the table came from, its angles, and the porosity of its sample
    beside the fill's, both measured one largest diameter inside the boundaries
    (the table holds for the fill's state)."""
    if table is None:
        return None
    c = table.conditions
    return {"source": sr["phi_table"], "kind": table.kind,
            "friction": table.mu.tolist(), "phi_deg": table.phi.tolist(),
            "porosity_biaxial": c.get("porosity_inner"),
            "porosity_fill": fill.report.get("porosity_settled"),
            "sigma3": c.get("sigma3")}


def run_slope_case(case: dict, out_dir, arch: str | None = None, log=None) -> dict:
    """Run a resolved slope case; returns (and writes) its summary."""
    from .strength import strength_reduction

    say, t0, out, th = start_case(case, out_dir, log)
    fill, record = build_case_fill(case, arch, say)
    w = fill.world
    try:
        t_built = _time.perf_counter()
        s = case["slope"]
        if s["profile"] is not None:
            profile = np.asarray(s["profile"], float)
            desc = {"profile": s["profile"]}
        else:
            crest = s["crest_x"]
            if crest is None:
                crest = case["fill"]["width"] - s["height"] / math.tan(math.radians(s["angle"]))
            if crest < 0:
                raise CaseError("slope.height", f"a {s['angle']:g} deg face {s['height']:g} m high "
                                                f"does not fit in the fill's width")
            if s["height"] > case["fill"]["height"]:
                raise CaseError("slope.height", f"{s['height']:g} m exceeds the fill's height "
                                                f"{case['fill']['height']:g} m")
            profile = slope_profile(s["height"], s["angle"], crest)
            desc = {"height": s["height"], "angle": s["angle"], "crest_x": crest}
        res, x_ref = carve_and_judge(case, fill, profile, out, th)
        say(f"{case['name']}: {res.verdict} after {res.steps} steps")
        pictures = []
        if case["output"]["plots"]:
            pictures = write_pictures(out, fill, res.evaluation, x_ref, res.history, case["name"])
        fos = None
        sr = case["strength_reduction"]
        if sr["enabled"] and res.verdict == "stable":
            table = phi_table(case, fill, out, say)
            try:
                fos = strength_reduction(fill, th, step=sr["step"], max_factor=sr["max_factor"],
                                         refine=sr["refine"], trial_steps=sr["trial_steps"],
                                         check_every=case["judge"]["check_every"], log=say,
                                         mode=sr["mode"], table=table,
                                         restart=sr["restart"], ramp_steps=sr["ramp_steps"],
                                         settle_steps=sr["settle_steps"])
            except ValueError as exc:      # the fill's friction off the table
                raise CaseError("strength_reduction.phi_table", str(exc)) from None
            fos["phi_table"] = _table_record(table, fill, sr)
            say(f"{case['name']}: FoS {fos['fos']} ({sr['mode']}, bracket {fos['bracket']})")
        elif sr["enabled"]:
            fos = {"fos": None, "mode": sr["mode"],
                   "note": f"the slope is {res.verdict} before any reduction"}
        summary = {"case": case["name"], "kind": "slope", "slope": desc, **res.summary(),
                   "thresholds": th.as_dict(), "fill": fill.report,
                   "material": {"file": record, "used": fill.spec.material,
                                "contact": fill.spec.contact},
                   "strength_reduction": fos, "pictures": pictures,
                   "history": "history.csv", "n_particles": int(len(fill.active_fill())),
                   "dt": w.dt, "arch": w.arch, "tidem_version": __version__,
                   "wall_seconds": round(_time.perf_counter() - t0, 3),
                   "timings": {"build_s": round(t_built - t0, 3)}}
        summary = tio.jsonable(summary)
        tio.atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
        return summary
    finally:
        w.destroy()
