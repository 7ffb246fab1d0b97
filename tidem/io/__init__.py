"""Input/output for tidem: case files, histories, snapshots, VTK, checkpoints.

Pure numpy / Pillow / PyYAML (matplotlib only for the ``plot_*`` functions); nothing here
needs the compute backend, so case checking and post-processing stay fast.
"""

from .atomic import atomic_open, atomic_write_bytes, atomic_write_text
from .case_schema import CASE_SCHEMA, damping_ratio_from_restitution, load_case, material_kwargs
from .checkpoint import (
    checkpoint_path, latest_checkpoint, list_checkpoints, load_checkpoint,
    prune_checkpoints, save_checkpoint, write_checkpoint,
)
from .history import HistoryWriter, read_history
from .jsonable import jsonable
from .lab_schema import LAB_CASE_SCHEMA, is_lab_case
from .plots import (
    plot_calibration_fit, plot_force_displacement, plot_hysteresis, plot_marsal, plot_mohr_circles, plot_survival,
    plot_oedometer, plot_plastic_strain, plot_stress_ratio,
    plot_triaxial, plot_xy,
)
from .progress import NullProgress, progress
from .schema import (
    REQUIRED, Any, CaseError, ListOf, OneOf, Open, Param, Section, Union, Vector,
    apply_overrides, deep_merge, parse_override, schema_docs, set_by_path, validate,
)
from .snapshot import apply_colormap, snapshot_2d, snapshot_3d, snapshot_frame
from .vtk import VtkSeries, write_points_vtp, write_walls_vtp

__all__ = [
    "atomic_open", "atomic_write_bytes", "atomic_write_text",
    "CASE_SCHEMA", "LAB_CASE_SCHEMA", "is_lab_case", "load_case", "damping_ratio_from_restitution",
    "save_checkpoint", "load_checkpoint", "write_checkpoint", "checkpoint_path",
    "list_checkpoints", "latest_checkpoint", "prune_checkpoints",
    "HistoryWriter", "read_history", "jsonable", "material_kwargs",
    "plot_xy", "plot_triaxial", "plot_calibration_fit", "plot_stress_ratio", "plot_oedometer",
    "plot_hysteresis", "plot_plastic_strain", "plot_mohr_circles", "plot_force_displacement",
    "plot_marsal", "plot_survival",
    "progress", "NullProgress",
    "REQUIRED", "Any", "CaseError", "ListOf", "OneOf", "Open", "Param", "Section", "Union", "Vector",
    "validate", "schema_docs", "set_by_path", "apply_overrides", "deep_merge", "parse_override",
    "snapshot_2d", "snapshot_3d", "snapshot_frame", "apply_colormap",
    "VtkSeries", "write_points_vtp", "write_walls_vtp",
]
