"""The DEM side of the gap diagnosis: a lab simulator whose grains can break.

:class:`tidem.calibrate.simulator.LabSimulator` runs a compression case without the
case's ``breakage:`` section.  :class:`CrushableLabSimulator` is the same simulator with
the fragment replacement of the lab runner (:func:`tidem.lab.cases.start_breakage`,
seed 003 §2.2) attached during shearing, for the points that set a Weibull
characteristic strength (``breakage.sigma0``, the DEM form of the ``breakage`` effect,
:mod:`.effects`); a point without one runs the same sample unbreakable, the limit of
an infinite strength.  The breakage keys change no packing: every point shears the
sample the case's own preparation makes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..calibrate.simulator import LabSimulator, _preparation_case, _set_materials, apply_parameters, \
    prepared_sample

__all__ = ["CrushableLabSimulator", "SIGMA0"]

SIGMA0 = "breakage.sigma0"


@dataclass
class CrushableLabSimulator(LabSimulator):
    """A :class:`LabSimulator` that attaches the case's fragment replacement to the
    points that set ``breakage.sigma0`` (the case needs a ``breakage:`` section; its
    ``model`` is switched to ``frm`` for those points)."""

    def __call__(self, values: dict) -> dict:
        if SIGMA0 not in values:
            return super().__call__(values)
        self.calls += 1
        case = apply_parameters(self.case, values)
        case["breakage"]["model"] = "frm"
        packing = {k: v for k, v in values.items() if not k.startswith("breakage.")}
        reference = _preparation_case(self.case, packing)
        if self.pressures is not None:
            case["test"]["sigma3"] = list(self.pressures)
        return _crushable_curves(case, reference, self.arch)


def _crushable_curves(case: dict, reference: dict, arch) -> dict:
    """:func:`tidem.calibrate.simulator.run_compression_curves` with the particles
    crushable during shearing (the lab runner's order: consolidate unbreakable, then
    attach the fragment replacement for the test); each curve also gives its breakages."""
    from ..lab import cases as LC

    t0 = time.perf_counter()
    sample, saved, densified = prepared_sample(reference, arch)
    curves = []
    for run in LC.plan_runs(case):
        sample.restore(saved)
        _set_materials(case, sample)
        LC.consolidate(case, sample, run.stress, densified)
        test = LC.make_test(case, sample, run)
        test.snapshots = False
        crushing = LC.start_breakage(case, sample)
        try:
            test.run(None)
        finally:
            crushing[0].detach()
        rows = LC._shear_rows(test)
        curves.append({"sigma3": float(run.pressure),
                       **{key: np.asarray(rows[key], float).tolist() for key in ("eps1", "q", "eps_v")},
                       "sigma3_measured": np.asarray(rows["sigma3"], float).tolist(),
                       "breakages": len(crushing[0].events)})
    return {"curves": curves, "n_particles": int(sample.world.n),
            "seconds": round(time.perf_counter() - t0, 3)}
