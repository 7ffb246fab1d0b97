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

from dataclasses import dataclass

from ..calibrate.simulator import LabSimulator, _preparation_case, apply_parameters, \
    run_compression_curves

__all__ = ["CrushableLabSimulator", "SIGMA0"]

SIGMA0 = "breakage.sigma0"


@dataclass
class CrushableLabSimulator(LabSimulator):
    """A :class:`LabSimulator` that attaches the case's fragment replacement to the
    points that set ``breakage.sigma0`` (the case needs a ``breakage:`` section; its
    ``model`` is switched to ``frm`` for those points)."""

    def simulate(self, values: dict) -> dict:
        # one packing (LabSimulator.__call__ averages the replicates' packings)
        if SIGMA0 not in values:
            return super().simulate(values)
        self.calls += 1
        case = apply_parameters(self.case, values)
        case["breakage"]["model"] = "frm"
        packing = {k: v for k, v in values.items() if not k.startswith("breakage.")}
        reference = _preparation_case(self.case, packing)
        if self.pressures is not None:
            case["test"]["sigma3"] = list(self.pressures)
        return run_compression_curves(case, reference, self.arch, crushable=True)


