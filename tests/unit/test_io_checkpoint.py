"""Checkpoints: round trip, naming, latest, pruning."""

import numpy as np
import pytest

from tidem.io.checkpoint import (
    checkpoint_path, latest_checkpoint, list_checkpoints, load_checkpoint, save_checkpoint, write_checkpoint,
)


def sample_state(n=5):
    rng = np.random.default_rng(3)
    return {"position": rng.random((n, 3)), "radius": rng.random(n).astype(np.float32),
            "material": np.arange(n, dtype=np.int32), "time": 0.125, "step": 42, "label": "dense"}


def test_round_trip_arrays_scalars_and_meta(tmp_path):
    state = sample_state()
    meta = {"case": {"name": "settle", "engine": {"dt": 1e-5}}, "step": 42, "time": 0.125,
            "version": "0.1.0", "counts": np.array([1, 2])}
    path = save_checkpoint(tmp_path / "c.npz", state, meta)
    loaded, loaded_meta = load_checkpoint(path)
    np.testing.assert_array_equal(loaded["position"], state["position"])
    assert loaded["radius"].dtype == np.float32 and loaded["material"].dtype == np.int32
    assert loaded["time"] == 0.125 and loaded["step"] == 42 and loaded["label"] == "dense"
    assert loaded_meta["case"] == meta["case"] and loaded_meta["counts"] == [1, 2]
    assert loaded_meta["checkpoint_format"] == 1


def test_reserved_key_and_object_arrays_rejected(tmp_path):
    with pytest.raises(ValueError):
        save_checkpoint(tmp_path / "c.npz", {"__meta__": 1}, {})
    with pytest.raises(TypeError):
        save_checkpoint(tmp_path / "c.npz", {"bad": np.array([{}, 1], dtype=object)}, {})
    assert not (tmp_path / "c.npz").exists()


def test_latest_and_prune_keep_newest(tmp_path):
    assert latest_checkpoint(tmp_path) is None
    assert latest_checkpoint(tmp_path / "missing") is None
    for step in (100, 2000, 300, 40000):
        write_checkpoint(tmp_path, step, {"x": np.zeros(2)}, {"time": step * 1e-3}, keep=3)
    (tmp_path / "notes.txt").write_text("not a checkpoint")
    assert [step for step, _ in list_checkpoints(tmp_path)] == [300, 2000, 40000]
    latest = latest_checkpoint(tmp_path)
    assert latest == checkpoint_path(tmp_path, 40000) and latest.name == "checkpoint_0000040000.npz"
    _, meta = load_checkpoint(latest)
    assert meta["step"] == 40000 and meta["time"] == 40.0


def test_keep_none_keeps_everything(tmp_path):
    for step in range(5):
        write_checkpoint(tmp_path, step, {"x": np.zeros(1)}, {}, keep=None)
    assert len(list_checkpoints(tmp_path)) == 5
