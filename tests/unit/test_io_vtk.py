"""VTK XML output, checked by parsing it back independently of the writer."""

import base64
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tidem.io.vtk import VtkSeries, write_points_vtp, write_walls_vtp

NUMPY_TYPES = {"Float64": "<f8", "Float32": "<f4", "Int64": "<i8", "Int32": "<i4", "UInt8": "u1"}


def decode(element):
    """DataArray -> numpy array, for inline binary (UInt64 header) or ascii."""
    dtype = np.dtype(NUMPY_TYPES[element.get("type")])
    components = int(element.get("NumberOfComponents", "1"))
    if element.get("format") == "binary":
        raw = base64.b64decode(element.text.strip())
        size = int(np.frombuffer(raw[:8], "<u8")[0])
        values = np.frombuffer(raw[8:8 + size], dtype)
        assert len(raw) == 8 + size
    else:
        values = np.array(element.text.split(), dtype=dtype)
    return values.reshape(-1, components) if components > 1 else values


def arrays(parent):
    return {a.get("Name"): decode(a) for a in parent.findall("DataArray")} if parent is not None else {}


@pytest.mark.parametrize("binary", [True, False])
def test_points_round_trip(tmp_path, binary):
    rng = np.random.default_rng(1)
    positions, velocity = rng.random((6, 3)), rng.random((6, 3))
    radius, ids = rng.random(6), np.arange(6, dtype=np.int32)
    path = write_points_vtp(tmp_path / "p.vtp", positions,
                            {"radius": radius, "velocity": velocity, "id": ids}, time=0.5, binary=binary)
    root = ET.parse(path).getroot()
    assert root.get("type") == "PolyData" and root.get("header_type") == "UInt64"
    piece = root.find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == "6" and piece.get("NumberOfVerts") == "6"
    np.testing.assert_array_equal(arrays(piece.find("Points"))["Points"], positions)
    data = arrays(piece.find("PointData"))
    np.testing.assert_array_equal(data["radius"], radius)
    np.testing.assert_array_equal(data["velocity"], velocity)
    np.testing.assert_array_equal(data["id"], ids)
    verts = arrays(piece.find("Verts"))
    np.testing.assert_array_equal(verts["connectivity"], np.arange(6))
    np.testing.assert_array_equal(verts["offsets"], np.arange(1, 7))
    assert arrays(root.find("PolyData/FieldData"))["TimeValue"].tolist() == [0.5]


def test_2d_points_and_vectors_are_padded_to_3_components(tmp_path):
    path = write_points_vtp(tmp_path / "p2.vtp", [[1.0, 2.0]], {"velocity": [[3.0, 4.0]], "stuck": [True]})
    piece = ET.parse(path).getroot().find("PolyData/Piece")
    assert arrays(piece.find("Points"))["Points"].tolist() == [[1.0, 2.0, 0.0]]
    data = arrays(piece.find("PointData"))
    assert data["velocity"].tolist() == [[3.0, 4.0, 0.0]] and data["stuck"].tolist() == [1]
    with pytest.raises(ValueError, match="expected 1"):
        write_points_vtp(tmp_path / "bad.vtp", [[1.0, 2.0]], {"radius": [1.0, 2.0]})


def test_walls_lines_and_polygons_with_cell_data_in_vtk_order(tmp_path):
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    segment = np.array([[0, 0], [2, 0]], float)
    path = write_walls_vtp(tmp_path / "walls.vtp", [square, segment], {"force": [10.0, 20.0]})
    piece = ET.parse(path).getroot().find("PolyData/Piece")
    assert piece.get("NumberOfLines") == "1" and piece.get("NumberOfPolys") == "1"
    points = arrays(piece.find("Points"))["Points"]
    assert points.shape == (6, 3) and points[5].tolist() == [2.0, 0.0, 0.0]
    lines, polys = arrays(piece.find("Lines")), arrays(piece.find("Polys"))
    assert lines["connectivity"].tolist() == [4, 5] and lines["offsets"].tolist() == [2]
    assert polys["connectivity"].tolist() == [0, 1, 2, 3] and polys["offsets"].tolist() == [4]
    cells = arrays(piece.find("CellData"))
    # Lines come before polygons in VTK's cell numbering.
    assert cells["polygon_index"].tolist() == [1, 0] and cells["force"].tolist() == [20.0, 10.0]


def test_series_keeps_pvd_current_and_resumes(tmp_path):
    series = VtkSeries(tmp_path, "particles")
    for step in (0, 100, 200):
        series.write(step, step * 1e-3, np.zeros((2, 3)), radius=np.ones(2))
    series.write(100, 0.1, np.ones((2, 3)), radius=np.ones(2))  # rewritten step replaces its entry
    datasets = ET.parse(tmp_path / "particles.pvd").getroot().findall("Collection/DataSet")
    assert [d.get("file") for d in datasets] == [f"particles_{s:010d}.vtp" for s in (0, 100, 200)]
    assert [float(d.get("timestep")) for d in datasets] == [0.0, 0.1, 0.2]
    assert all((tmp_path / d.get("file")).exists() for d in datasets)

    resumed = VtkSeries(tmp_path, "particles", resume_step=100)
    assert [entry[0] for entry in resumed.entries] == [0, 100]
    resumed.write(150, 0.15, np.zeros((1, 3)))
    datasets = ET.parse(tmp_path / "particles.pvd").getroot().findall("Collection/DataSet")
    assert [d.get("file") for d in datasets] == [f"particles_{s:010d}.vtp" for s in (0, 100, 150)]
    assert VtkSeries(tmp_path, "particles").entries == []  # a fresh run starts a fresh index


def test_series_of_walls(tmp_path):
    series = VtkSeries(tmp_path, "walls")
    series.write_walls(0, 0.0, [np.array([[0, 0], [1, 0]], float)])
    piece = ET.parse(series.file_path(0)).getroot().find("PolyData/Piece")
    assert piece.get("NumberOfLines") == "1"
    assert ET.parse(tmp_path / "walls.pvd").getroot().find("Collection/DataSet").get("file") == "walls_0000000000.vtp"
