"""Sim-to-real gap diagnosis: where a calibrated model misses the data, and which unmodelled
effect closes the gap (``tidem gap CASE.yaml``, docs/gap.md).

* ``effects``: the catalogue of unmodelled effects (rolling resistance, breakage,
  up-scaling; users register their own), each a parametrised change of the model;
* ``model``: a closed-form biaxial model with those effects built in, for the
  withheld-effect suite and quick runs;
* ``features``: named curve features and where along the strain axis a residual lies;
* ``diagnosis``: calibrate the base, score each effect by the held-out gap it leaves,
  rank, and say when no effect is needed or a remainder stays unexplained;
* ``screen``: the cheap screen for DEM simulators (shared sensitivities, a dose scan per
  effect, linear fits; the fitted points then simulated);
* ``dem``: a DEM lab simulator whose grains can break (the breakage effect's DEM form);
* ``withheld``: "measured" data with an effect the diagnosis is not told about (made by
  the closed-form model, or by DEM: the DEM withheld-effect suite);
* ``case``, ``report``: the case file, report.md, gap.json and the PNGs.
"""

from .diagnosis import Options, diagnose, noise_floor
from .effects import EFFECTS, DemEffects, Effect, catalogue, get_effect, register_effect
from .model import EffectModel

__all__ = ["Options", "diagnose", "noise_floor", "EFFECTS", "Effect", "DemEffects", "catalogue",
           "get_effect", "register_effect", "EffectModel"]
