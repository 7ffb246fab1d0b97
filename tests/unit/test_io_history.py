"""History CSV: round trip, resume truncation, partial trailing rows."""

import numpy as np
import pytest

from tidem.io.history import HistoryWriter, read_history

COLUMNS = ["step", "time", "kinetic_energy"]


def write_rows(path, steps, **kwargs):
    with HistoryWriter(path, COLUMNS, **kwargs) as history:
        for step in steps:
            history.append({"step": step, "time": step * 1e-4, "kinetic_energy": 1.0 / (step + 1)})
    return history


def test_round_trip_keeps_types_and_full_precision(tmp_path):
    path = tmp_path / "history.csv"
    write_rows(path, [0, 100, 200])
    assert path.read_text().splitlines()[0] == "step,time,kinetic_energy"
    data = read_history(path)
    assert data["step"].dtype == np.int64 and data["step"].tolist() == [0, 100, 200]
    np.testing.assert_array_equal(data["kinetic_energy"], [1.0, 1.0 / 101, 1.0 / 201])


def test_rows_are_flushed_while_the_writer_is_open(tmp_path):
    path = tmp_path / "h.csv"
    history = HistoryWriter(path, COLUMNS)
    history.append([5, np.float64(0.5), np.float32(2.0)])
    assert read_history(path)["step"].tolist() == [5]
    history.close()


def test_resume_drops_rows_after_the_checkpoint_step(tmp_path):
    path = tmp_path / "h.csv"
    write_rows(path, [0, 100, 200, 300])
    resumed = write_rows(path, [300, 400], resume_step=200)
    assert read_history(path)["step"].tolist() == [0, 100, 200, 300, 400]
    assert resumed.rows_written == 5


def test_resume_ignores_a_row_cut_by_a_crash(tmp_path):
    path = tmp_path / "h.csv"
    write_rows(path, [0, 100])
    with open(path, "a") as handle:
        handle.write("200,0.02")  # no newline: the run died mid-row
    assert read_history(path)["step"].tolist() == [0, 100]
    write_rows(path, [200], resume_step=100)
    assert read_history(path)["step"].tolist() == [0, 100, 200]


def test_new_writer_replaces_an_old_file(tmp_path):
    path = tmp_path / "h.csv"
    write_rows(path, [0, 100])
    write_rows(path, [0])
    assert read_history(path)["step"].tolist() == [0]


def test_mismatched_rows_and_headers_are_rejected(tmp_path):
    path = tmp_path / "h.csv"
    with HistoryWriter(path, COLUMNS) as history:
        with pytest.raises(ValueError, match="missing"):
            history.append({"step": 1, "time": 0.0})
        with pytest.raises(ValueError, match="3 columns"):
            history.append([1, 2])
        with pytest.raises(TypeError):
            history.append([1, "fast", 0.0])
    with pytest.raises(ValueError, match="differ"):
        HistoryWriter(path, ["step", "other"], resume_step=0)


def test_empty_history_reads_as_empty_columns(tmp_path):
    path = tmp_path / "h.csv"
    HistoryWriter(path, COLUMNS).close()
    data = read_history(path)
    assert list(data) == COLUMNS and all(len(v) == 0 for v in data.values())
