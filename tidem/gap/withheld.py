"""Withheld-effect data: synthetic "measured" curves made with an effect the diagnosis is not told.

Each dataset is the closed-form :class:`.model.EffectModel` at a base parameter set with
one effect at a strength (or none, or one outside the catalogue: a pressure-dependent
contact stiffness, moduli as (sigma3 / 100 kPa)^(1/3), the Hertz-Mindlin exponent), with a
seeded 1 % scatter.  :func:`suite` lists the datasets the tests and
``scripts/make_withheld_data.py`` use: each catalogued effect at its two strengths, the
no-missing-effect dataset and the uncatalogued one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..calibrate.data import Curve
from .effects import EFFECTS, catalogue
from .model import EffectModel

__all__ = ["Withheld", "suite", "withheld_curves", "BASE_TRUTH", "PRESSURES", "UNCATALOGUED"]

BASE_TRUTH = {"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}
PRESSURES = (50e3, 100e3, 200e3, 400e3)
UNCATALOGUED = ("stiffness_exponent", 1.0 / 3.0)


@dataclass(frozen=True)
class Withheld:
    """One dataset: ``effect`` (a catalogue name, ``None`` for none, or ``uncatalogued``)."""

    effect: str | None
    strength: float = 0.0
    noise: float = 0.01
    seed: int = 1

    @property
    def label(self) -> str:
        return "none" if self.effect is None else f"{self.effect}_{self.strength:.3g}"

    def values(self) -> dict:
        values = dict(BASE_TRUTH)
        if self.effect == "uncatalogued":
            values[UNCATALOGUED[0]] = self.strength or UNCATALOGUED[1]
        elif self.effect is not None:
            values[EFFECTS[self.effect].parameter] = self.strength
        return values


def withheld_curves(data: Withheld, pressures=PRESSURES, max_strain: float = 0.05, points: int = 61) -> list[Curve]:
    model = EffectModel(tuple(pressures), max_strain, points, data.noise, data.seed)
    return [Curve(c["sigma3"], np.asarray(c["eps1"]), np.asarray(c["q"]), np.asarray(c["eps_v"]),
                  source=f"withheld {data.label}") for c in model.curves(data.values())]


def suite(noise: float = 0.01, seed: int = 1) -> list[Withheld]:
    out = [Withheld(None, 0.0, noise, seed)]
    for effect in catalogue(["rolling_resistance", "breakage", "upscaling"]):
        out += [Withheld(effect.name, s, noise, seed) for s in effect.strengths]
    out.append(Withheld("uncatalogued", UNCATALOGUED[1], noise, seed))
    return out
