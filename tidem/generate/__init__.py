"""Sample generation: particle size distributions, initial packings and clump
templates (no taichi)."""
from .clumps import ClumpTemplate, angular, elongated

from .packing import (
    DEFAULT_INSERTION_FRACTION,
    ClumpPacking,
    InsertionError,
    Packing,
    hex_lattice_2d,
    lattice,
    porosity,
    porosity_box,
    porosity_cylinder,
    random_box,
    random_box_clumps,
    random_cylinder,
    read_xyzr,
    void_ratio,
    write_xyzr,
)
from .psd import (
    PSD,
    Fractal,
    Mono,
    Sieve,
    Uniform,
    expected_count,
    grading_curve,
    particle_volume,
    psd_from_spec,
    solid_volume,
)

__all__ = [
    "PSD", "Mono", "Uniform", "Sieve", "Fractal", "psd_from_spec", "grading_curve",
    "expected_count", "particle_volume", "solid_volume",
    "Packing", "InsertionError", "DEFAULT_INSERTION_FRACTION", "random_box", "random_cylinder",
    "ClumpPacking", "random_box_clumps",
    "lattice", "hex_lattice_2d", "read_xyzr", "write_xyzr",
    "porosity_box", "porosity_cylinder", "void_ratio", "porosity",
    "ClumpTemplate", "elongated", "angular",
]
