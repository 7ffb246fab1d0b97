"""VTK XML PolyData (``.vtp``) and collection (``.pvd``) files for ParaView.

Arrays are stored inline as base64 binary (or ASCII on request) with a
UInt64 size header, the layout VTK's own XML readers expect, so no VTK
installation is needed to write them. 2-component arrays (2D positions and
velocities) are padded to 3 components because ParaView's glyph and vector
filters require 3.
"""

from __future__ import annotations

import base64
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .atomic import atomic_write_bytes

__all__ = ["write_points_vtp", "write_walls_vtp", "VtkSeries"]

_VTK_TYPE_NAMES = {
    np.dtype(np.float64): "Float64", np.dtype(np.float32): "Float32",
    np.dtype(np.int64): "Int64", np.dtype(np.int32): "Int32",
    np.dtype(np.int16): "Int16", np.dtype(np.int8): "Int8",
    np.dtype(np.uint64): "UInt64", np.dtype(np.uint32): "UInt32",
    np.dtype(np.uint16): "UInt16", np.dtype(np.uint8): "UInt8",
}


def _as_vtk_array(values) -> np.ndarray:
    array = np.asarray(values)
    if array.dtype == np.bool_:
        array = array.astype(np.uint8)
    if array.dtype.newbyteorder("=") not in _VTK_TYPE_NAMES:
        array = array.astype(np.float64)
    return np.ascontiguousarray(array, dtype=array.dtype.newbyteorder("<"))


def _pad_to_3d(array: np.ndarray) -> np.ndarray:
    if array.ndim == 2 and array.shape[1] == 2:
        return np.column_stack([array, np.zeros(len(array), dtype=array.dtype)])
    return array


def _encode(array: np.ndarray, binary: bool) -> str:
    if not binary:
        return " ".join(repr(v) for v in array.ravel().tolist())
    data = array.tobytes()
    header = np.array([len(data)], dtype="<u8").tobytes()
    return base64.b64encode(header + data).decode("ascii")


def _add_data_array(parent: ET.Element, name: str, values, binary: bool) -> None:
    array = _as_vtk_array(values)
    components = 1 if array.ndim == 1 else int(np.prod(array.shape[1:]))
    element = ET.SubElement(parent, "DataArray", {
        "type": _VTK_TYPE_NAMES[array.dtype.newbyteorder("=")],
        "Name": name,
        "NumberOfComponents": str(components),
        "format": "binary" if binary else "ascii",
    })
    element.text = _encode(array, binary)


def _add_cell_block(piece: ET.Element, tag: str, cells: Sequence[np.ndarray], binary: bool) -> None:
    """Connectivity and offsets of Verts/Lines/Polys, as VTK lists them."""
    block = ET.SubElement(piece, tag)
    connectivity = np.concatenate(cells).astype(np.int64) if cells else np.zeros(0, np.int64)
    offsets = np.cumsum([len(c) for c in cells], dtype=np.int64)
    _add_data_array(block, "connectivity", connectivity, binary)
    _add_data_array(block, "offsets", offsets, binary)


def _check_length(name: str, values, count: int) -> None:
    if len(np.asarray(values)) != count:
        raise ValueError(f"{name!r} has {len(np.asarray(values))} entries, expected {count}")


def _polydata_document(points: np.ndarray, verts=(), lines=(), polys=(),
                       point_data: Mapping | None = None, cell_data: Mapping | None = None,
                       time: float | None = None, binary: bool = True) -> bytes:
    root = ET.Element("VTKFile", {"type": "PolyData", "version": "1.0",
                                  "byte_order": "LittleEndian", "header_type": "UInt64"})
    polydata = ET.SubElement(root, "PolyData")
    if time is not None:
        # ParaView reads a TimeValue field as the dataset's time.
        _add_data_array(ET.SubElement(polydata, "FieldData"), "TimeValue", np.array([float(time)]), binary)
    piece = ET.SubElement(polydata, "Piece", {
        "NumberOfPoints": str(len(points)), "NumberOfVerts": str(len(verts)),
        "NumberOfLines": str(len(lines)), "NumberOfStrips": "0", "NumberOfPolys": str(len(polys)),
    })
    if point_data:
        block = ET.SubElement(piece, "PointData")
        for name, values in point_data.items():
            _check_length(name, values, len(points))
            _add_data_array(block, name, _pad_to_3d(np.asarray(values)), binary)
    if cell_data:
        block = ET.SubElement(piece, "CellData")
        for name, values in cell_data.items():
            _add_data_array(block, name, _pad_to_3d(np.asarray(values)), binary)
    _add_data_array(ET.SubElement(piece, "Points"), "Points", points, binary)
    for tag, cells in (("Verts", verts), ("Lines", lines), ("Polys", polys)):
        if len(cells):
            _add_cell_block(piece, tag, list(cells), binary)
    ET.indent(root)
    return b'<?xml version="1.0"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def _points_3d(positions) -> np.ndarray:
    points = np.asarray(positions, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise ValueError(f"positions must have shape (N, 2) or (N, 3), got {points.shape}")
    return _pad_to_3d(points)


def write_points_vtp(path: str | os.PathLike, positions, point_data: Mapping | None = None,
                     time: float | None = None, binary: bool = True) -> Path:
    """Particles as VTK points (one vertex cell each) with per-point arrays.

    ``point_data`` maps names to (N,) scalars or (N, k) vectors, e.g.
    ``{'radius': r, 'velocity': v}``.
    """
    points = _points_3d(positions)
    verts = np.arange(len(points), dtype=np.int64).reshape(-1, 1)
    document = _polydata_document(points, verts=verts, point_data=point_data, time=time, binary=binary)
    atomic_write_bytes(path, document)
    return Path(path)


def write_walls_vtp(path: str | os.PathLike, polygons: Sequence, cell_data: Mapping | None = None,
                    time: float | None = None, binary: bool = True) -> Path:
    """Wall geometry: each item is a (k, 2|3) vertex array.

    Two vertices make a line (2D walls), three or more a polygon. Every cell
    gets a ``polygon_index`` (its position in ``polygons``) so walls can be
    picked apart in ParaView; ``cell_data`` adds arrays with one entry per item.
    """
    vertex_arrays = [_points_3d(p) for p in polygons]
    if any(len(v) < 2 for v in vertex_arrays):
        raise ValueError("each wall polygon needs at least 2 vertices")
    starts = np.cumsum([0] + [len(v) for v in vertex_arrays])
    cells = [np.arange(s, s + len(v)) for s, v in zip(starts, vertex_arrays)]
    line_items = [i for i, v in enumerate(vertex_arrays) if len(v) == 2]
    poly_items = [i for i, v in enumerate(vertex_arrays) if len(v) > 2]
    # VTK numbers cells verts, then lines, then polys: cell data must follow that order.
    cell_order = line_items + poly_items
    arrays = {"polygon_index": np.arange(len(vertex_arrays), dtype=np.int32)}
    for name, values in (cell_data or {}).items():
        _check_length(name, values, len(vertex_arrays))
        arrays[name] = values
    ordered = {name: np.asarray(values)[cell_order] for name, values in arrays.items()}
    points = np.concatenate(vertex_arrays) if vertex_arrays else np.zeros((0, 3))
    document = _polydata_document(points, lines=[cells[i] for i in line_items],
                                  polys=[cells[i] for i in poly_items],
                                  cell_data=ordered, time=time, binary=binary)
    atomic_write_bytes(path, document)
    return Path(path)


class VtkSeries:
    """A time series of ``.vtp`` files indexed by a ``.pvd`` collection.

    Files are ``{name}_{step:010d}.vtp`` in ``directory``; ``{name}.pvd`` is
    rewritten atomically after every file, so ParaView can open it while the
    run is going. Use one series per kind of geometry (particles, walls).
    ``resume_step`` keeps the entries of an existing collection up to that
    step, for a run restarted from a checkpoint.
    """

    def __init__(self, directory: str | os.PathLike, name: str = "particles",
                 resume_step: int | None = None, binary: bool = True):
        self.directory = Path(directory)
        self.name = name
        self.binary = binary
        self.pvd_path = self.directory / f"{name}.pvd"
        self._entries: dict[int, tuple[float, str]] = {}
        if resume_step is not None and self.pvd_path.exists():
            self._entries = {step: entry for step, entry in self._read_entries().items() if step <= resume_step}

    @property
    def entries(self) -> list[tuple[int, float, str]]:
        """``(step, time, file name)`` for every indexed file, in step order."""
        return [(step, time, file) for step, (time, file) in sorted(self._entries.items())]

    def file_path(self, step: int) -> Path:
        return self.directory / f"{self.name}_{step:010d}.vtp"

    def write(self, step: int, time: float, positions, **point_data) -> Path:
        """Write the particles at ``step`` and index them."""
        path = write_points_vtp(self.file_path(step), positions, point_data, time=time, binary=self.binary)
        self._register(step, time, path)
        return path

    def write_walls(self, step: int, time: float, polygons: Sequence, **cell_data) -> Path:
        """Write wall geometry at ``step`` and index it."""
        path = write_walls_vtp(self.file_path(step), polygons, cell_data, time=time, binary=self.binary)
        self._register(step, time, path)
        return path

    def _register(self, step: int, time: float, path: Path) -> None:
        self._entries[int(step)] = (float(time), path.name)
        atomic_write_bytes(self.pvd_path, self._collection_document())

    def _collection_document(self) -> bytes:
        root = ET.Element("VTKFile", {"type": "Collection", "version": "0.1", "byte_order": "LittleEndian"})
        collection = ET.SubElement(root, "Collection")
        for _, time, file in self.entries:
            ET.SubElement(collection, "DataSet", {"timestep": repr(time), "group": "", "part": "0", "file": file})
        ET.indent(root)
        return b'<?xml version="1.0"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"

    def _read_entries(self) -> dict[int, tuple[float, str]]:
        pattern = re.compile(rf"^{re.escape(self.name)}_(\d+)\.vtp$")
        entries = {}
        for dataset in ET.parse(self.pvd_path).getroot().iter("DataSet"):
            match = pattern.match(dataset.get("file", ""))
            if match:
                entries[int(match.group(1))] = (float(dataset.get("timestep", 0.0)), match.group(0))
        return entries
