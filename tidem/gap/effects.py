"""The catalogue of unmodelled effects: each a parametrised change of the simulated model.

An :class:`Effect` names one parameter (its strength), the value at which the effect is
absent, the range its strength is fitted in, two strengths the withheld-effect suite
plants in synthetic data, and how it adds itself to each kind of simulator:

* to the closed-form :class:`.model.EffectModel` by its own parameter name (the model
  has the effect built in);
* to a DEM lab case (:class:`tidem.calibrate.simulator.LabSimulator`) through
  ``dem(case, value)``, a mapping of simulator parameters (material keys or key paths of
  the case, :mod:`tidem.calibrate.simulator`) that stand for the effect, or ``None``
  where tidem has no DEM form of it yet.

Built in: ``rolling_resistance`` (grain shape through a rolling-friction coefficient,
the material key ``rolling_friction``), ``breakage`` (grain crushing: in DEM the
Weibull fragment replacement of seed 003 §2.2 with the dose 1 / sigma0, run by
:class:`.dem.CrushableLabSimulator`; in the closed-form model a pressure-dependent
strength and dilatancy loss), ``upscaling`` (seed 002: grain sizes times
a factor at the same sample size, the PSD bounds ``specimen.psd.rmin/rmax``).  Users add
their own with :func:`register_effect`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

__all__ = ["Effect", "EFFECTS", "register_effect", "get_effect", "catalogue", "DemEffects"]


@dataclass(frozen=True)
class Effect:
    name: str
    parameter: str                 # the strength, a parameter of the simulator
    neutral: float                 # strength at which the effect is absent
    initial: float                 # where a fit of the strength starts
    lower: float
    upper: float
    strengths: tuple               # two strengths planted by the withheld-effect suite
    description: str
    dem: Callable | None = field(default=None, compare=False)   # (case, value) -> lab parameters
    dem_case: Callable | None = field(default=None, compare=False)   # case -> case the DEM form needs
    scan: tuple = ()               # doses the screen simulates (tidem.gap.screen), in the DEM form's range

    def dem_parameters(self, case: dict, value: float) -> dict:
        if self.dem is None:
            raise ValueError(f"gap effect {self.name!r}: no DEM form in this tidem; register one with "
                             "tidem.gap.register_effect or use simulator: closed_form")
        return self.dem(case, float(value))


def _rolling(case: dict, value: float) -> dict:
    return {"rolling_friction": value}


def _rolling_law(case: dict) -> dict:
    # rolling_friction is only read by the rolling contact law (a World uses the first
    # material's); at mu_r = 0 the rolling moment is capped at zero: the linear law's response
    for material in case["materials"]:
        material["contact"] = "rolling"
    return case


# The breakage dose b = BREAKAGE_STRESS / sigma0: the inverse of the Weibull characteristic
# strength (seed 003 eq. 6), so b -> 0 is an unbreakable grain (the neutral base) and the
# dose grows with the share of grains that fail at a given stress.
BREAKAGE_STRESS = 0.05e6


def _breakage(case: dict, value: float) -> dict:
    return {"breakage.sigma0": BREAKAGE_STRESS / value} if value > 0 else {}


def _breakage_section(case: dict) -> dict:
    # Fragment replacement (tidem.breakage.frm) on the case's grains.  Without a breakage
    # model of its own the case gets seed 003's Weibull modulus and size effect (the schema's
    # defaults), the characteristic strength at the PSD's largest diameter, and only the
    # original grains breakable (their fragments, at most 0.46 of the parent's radius, fall
    # below d_min: one generation, which bounds the time step).  The base runs unbreakable;
    # the points that set a dose switch the model on (tidem.gap.dem.CrushableLabSimulator).
    b = case["breakage"]
    if b["model"] == "none":
        psd = case["specimen"]["psd"]
        b["d0"], b["d_min"] = 2.0 * psd["rmax"], 2.0 * 0.95 * psd["rmin"]
    b["model"] = "none"
    return case


def _upscaling(case: dict, value: float) -> dict:
    psd = case["specimen"]["psd"]
    return {"specimen.psd.rmin": psd["rmin"] * value, "specimen.psd.rmax": psd["rmax"] * value}


EFFECTS: dict[str, Effect] = {}


def register_effect(effect: Effect, replace: bool = False) -> Effect:
    """Add ``effect`` to the catalogue (``replace``: over one of the same name)."""
    if effect.name in EFFECTS and not replace:
        raise ValueError(f"gap effect {effect.name!r} is already in the catalogue (replace=True to swap it)")
    if not effect.lower <= effect.initial <= effect.upper:
        raise ValueError(f"gap effect {effect.name!r}: initial {effect.initial:g} outside "
                         f"[{effect.lower:g}, {effect.upper:g}]")
    EFFECTS[effect.name] = effect
    return effect


def get_effect(name: str) -> Effect:
    try:
        return EFFECTS[name]
    except KeyError:
        raise ValueError(f"gap effect {name!r} is not in the catalogue ({', '.join(EFFECTS)})") from None


def catalogue(names=None) -> list[Effect]:
    """The effects named (all of the catalogue when ``names`` is None)."""
    return [get_effect(n) for n in (names if names is not None else list(EFFECTS))]


register_effect(Effect(
    "rolling_resistance", "mu_r", 0.0, 0.05, 1e-4, 1.0, (0.08, 0.3),
    "rolling resistance at the contacts, standing for non-round grains (seed 002: spheres "
    "underestimate the peak of a real sand)", dem=_rolling, dem_case=_rolling_law, scan=(0.05, 0.1, 0.2, 0.4)))
register_effect(Effect(
    "breakage", "breakage", 0.0, 0.1, 1e-4, 1.0, (0.15, 0.4),
    "grain breakage: strength and dilatancy lost with pressure (seeds 003, 004)",
    dem=_breakage, dem_case=_breakage_section, scan=(0.05, 0.08, 0.12, 0.2)))
register_effect(Effect(
    "upscaling", "size_factor", 1.0, 1.5, 1.0, 6.0, (2.0, 4.0),
    "grain sizes scaled up at the same sample size (seed 002): fewer grains, a brittler curve",
    dem=_upscaling, scan=(1.15, 1.3, 1.5)))


@dataclass
class DemEffects:
    """A DEM lab simulator that also takes effect strengths: ``values`` holding an
    effect's parameter are translated into the lab parameters of its DEM form.  The
    case is first changed as the ``effects`` named need (``Effect.dem_case``: the
    rolling contact law for rolling resistance), so the base and every effect run on
    one law.  The catalogue is looked up by name when called, so it pickles to workers."""

    simulator: object
    effects: tuple = ()

    def __post_init__(self):
        import copy
        import dataclasses

        hooks = [e.dem_case for e in catalogue(list(self.effects)) if e.dem_case is not None]
        if hooks:
            from ..io import load_case

            case = copy.deepcopy(self.simulator.case)
            case.pop("smoke", None)
            for hook in hooks:
                case = hook(case)
            self.simulator = dataclasses.replace(self.simulator, case=load_case(case))

    def key(self) -> str:
        return "dem_effects:" + self.simulator.key()

    def translate(self, values: dict) -> dict:
        by_parameter = {e.parameter: e for e in EFFECTS.values()}
        out = {}
        for name, value in values.items():
            effect = by_parameter.get(name)
            if effect is None:
                out[name] = value
            else:
                out.update(effect.dem_parameters(self.simulator.case, value))
        return out

    def __call__(self, values: dict) -> dict:
        return self.simulator(self.translate(values))
