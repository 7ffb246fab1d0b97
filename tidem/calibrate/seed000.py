"""The published numbers of seed 000's response-surface calibration, as data.

Seed 000 (the PFC2D rockfill calibration by the response-surface method) gives
for each confining pressure the initial guess (Table 1), the coefficients of the
quadratic surface without cross terms (eq. 3) at each of 10 load steps
(Tables 2-4; columns a, b1..b3, c1..c3 for the normalised kn, ks, f of eq. 4-5),
and the identified parameters (Table 5).  Evaluating a table's surface at
Table 5 / Table 1 gives the deviator the paper's optimum predicts at each load
step (:func:`table_deviators`), in kPa as the tables are.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PRESSURES_KPA", "INITIAL", "IDENTIFIED", "SURFACES", "surface", "table_deviators"]

PRESSURES_KPA = (400.0, 600.0, 1200.0)

# Table 1: initial guesses kn~, ks~ [N/m], f~ per confining pressure [kPa]
INITIAL = {400.0: (8.0e7, 8.0e7, 0.9), 600.0: (1.2e8, 1.2e8, 0.9), 1200.0: (1.4e8, 1.4e8, 1.0)}

# Table 5: identified kn, ks [N/m], f
IDENTIFIED = {400.0: (86.504e6, 83.224e6, 0.9175), 600.0: (128.88e6, 124.45e6, 0.9192),
              1200.0: (144.31e6, 137.12e6, 1.0389)}

# Tables 2-4: load step rows a, b1, b2, b3, c1, c2, c3 (deviator in kPa)
SURFACES = {
    400.0: [
        [-26.0, -1505.0, 870.0, 1230.0, 850.0, -400.0, -600.0],
        [-1255.0, -2800.0, 2625.0, 3515.0, 1600.0, -1250.0, -1650.0],
        [-120.0, -3325.0, 685.0, 4040.0, 1850.0, -250.0, -1800.0],
        [1793.0, 2870.0, -5005.0, -1260.0, -600.0, 2550.0, 900.0],
        [6447.0, -12430.0, 1370.0, -155.0, 6500.0, -700.0, 450.0],
        [9443.0, -12030.0, -4455.0, -720.0, 6400.0, 2250.0, 800.0],
        [-4291.0, 3205.0, 5305.0, 1240.0, -950.0, -2750.0, 100.0],
        [-20630.0, 25270.0, 5960.0, 11940.0, -12000.0, -3100.0, -5400.0],
        [-24579.0, 31465.0, -2645.0, 20555.0, -15150.0, 1250.0, -8850.0],
        [-54751.0, 52535.0, 21190.0, 36745.0, -26050.0, -10600.0, -17050.0],
    ],
    600.0: [
        [-3733.0, 5510.0, 1670.0, 1090.0, -2600.0, -800.0, -500.0],
        [-2702.0, 4855.0, 1130.0, 875.0, -2250.0, -500.0, -250.0],
        [-3957.0, 7280.0, 1170.0, 1445.0, -3500.0, -500.0, -350.0],
        [-13691.0, 19685.0, 945.0, 9075.0, -9750.0, -250.0, -4050.0],
        [-6514.0, 19105.0, -2110.0, -1610.0, -9150.0, 1100.0, 1400.0],
        [3683.0, 26660.0, -13130.0, -17845.0, -13000.0, 6500.0, 9550.0],
        [-9866.0, 42955.0, -9960.0, -10210.0, -21150.0, 5000.0, 5900.0],
        [-12339.0, 59555.0, -15075.0, -15865.0, -29650.0, 7250.0, 8850.0],
        [1064.0, 47920.0, -26850.0, -19710.0, -23700.0, 13000.0, 10900.0],
        [-61362.0, 101415.0, -10325.0, 34545.0, -50450.0, 4850.0, -15950.0],
    ],
    1200.0: [
        [457.0, -625.0, 835.0, -265.0, 550.0, -350.0, 150.0],
        [-234.0, 160.0, 1090.0, 850.0, 300.0, -400.0, -300.0],
        [1150.0, -2275.0, 620.0, 1380.0, 1850.0, -100.0, -500.0],
        [48694.0, -98960.0, -3070.0, 2385.0, 52700.0, 1800.0, -850.0],
        [-3356.0, 4500.0, 2495.0, 1905.0, -1000.0, -1050.0, -250.0],
        [-10869.0, 15845.0, -2075.0, 11170.0, -6750.0, 1150.0, -4800.0],
        [-3229.0, 9035.0, 4210.0, -4680.0, -3050.0, -1900.0, 3600.0],
        [29202.0, -5755.0, -17810.0, -30510.0, 4050.0, 8700.0, 16200.0],
        [-89748.0, 75030.0, 52945.0, 53025.0, -36500.0, -25750.0, -24550.0],
        [-94191.0, 126100.0, 16225.0, 48875.0, -62400.0, -8150.0, -22050.0],
    ],
}


def surface(pressure_kpa: float):
    """The response surface of Table 2, 3 or 4 (:class:`.surface.QuadraticSurface`)."""
    from .surface import QuadraticSurface

    return QuadraticSurface.from_table(SURFACES[float(pressure_kpa)])


def table_deviators(pressure_kpa: float, parameters=None) -> np.ndarray:
    """Deviator [kPa] at the 10 load steps predicted by the surface of ``pressure_kpa``
    at ``parameters`` (kn, ks, f; default Table 5), normalised by Table 1 (eq. 5)."""
    p = float(pressure_kpa)
    x = np.asarray(IDENTIFIED[p] if parameters is None else parameters, float) / np.asarray(INITIAL[p])
    return surface(p)(x)
