"""Long runs' series on disk (pcs.plant.series, issue 14 item 5): the store gives back what was written, is
read-only, leaves no file behind, and a run on disk equals the same run in memory exactly."""

import os
import pickle
import tempfile

import numpy as np
import pytest

import pcs.plant.run as R
from pcs.plant.cycles import load_cycle
from pcs.plant.series import SeriesStore


def test_store_returns_the_blocks_written_and_leaves_no_file():
    before = set(os.listdir(tempfile.gettempdir()))
    s = SeriesStore(("a", "b"), 10)
    assert not (set(os.listdir(tempfile.gettempdir())) - before)  # unlinked as soon as it is open
    data = np.arange(20.0).reshape(2, 10)
    s.write_block(0, data[:, :4])
    s.write_block(4, data[:, 4:])
    np.testing.assert_array_equal(s["a"], data[0])
    np.testing.assert_array_equal(s["b"], data[1])
    with pytest.raises(ValueError, match="does not fit"):
        s.write_block(8, data[:, :4])
    with pytest.raises(ValueError):
        s["a"][0] = 1.0  # read-only
    with pytest.raises(KeyError, match="read-only"):
        s["a"] = np.zeros(10)
    s["extra"] = np.ones(3)
    assert list(s) == ["a", "b", "extra"] and len(s) == 3 and "extra" in s and "c" not in s
    back = pickle.loads(pickle.dumps(s))
    assert isinstance(back, dict) and set(back) == {"a", "b", "extra"}
    np.testing.assert_array_equal(back["b"], data[1])
    s.close()


class _Steps:
    """A controller that moves both commands every call (so that a block boundary shows in the series)."""

    dt_s = 3.0

    def __init__(self):
        self.k = 0

    def step(self, m, preview):
        from pcs.plant.plant import PlantCommand

        self.k += 1
        return PlantCommand(3.0 + (self.k % 5), 0.06 + 0.01 * (self.k % 3))


def test_a_run_on_disk_equals_the_run_in_memory(monkeypatch):
    """The same run with its series on disk (blocks of 37 steps, the last one partial) and in memory:
    every signal identical, the totals identical; the aux heater's column is reset between blocks."""
    cyc = load_cycle("sc03")
    heater = (lambda m: 50.0 if m.T_cab_C > 40.0 else 0.0)
    mem = R.run_cycle(_Steps(), cyc, duration_s=60.0, aux_heater=heater)
    monkeypatch.setattr(R, "SERIES_IN_MEMORY_MAX_STEPS", 0)
    monkeypatch.setattr(R, "_DISK_BLOCK", 37)
    disk = R.run_cycle(_Steps(), cyc, duration_s=60.0, aux_heater=heater)
    assert isinstance(disk["ts"], SeriesStore) and isinstance(mem["ts"], dict)
    assert list(disk["ts"]) == list(mem["ts"])
    assert np.any(mem["ts"]["Q_aux_W"] > 0) and np.any(mem["ts"]["Q_aux_W"] == 0)
    for key in mem["ts"]:
        np.testing.assert_array_equal(disk["ts"][key], mem["ts"][key], err_msg=key)
    assert disk["totals"] == mem["totals"]


def test_of_keeps_object_arrays_in_memory_and_every_dtype_and_shape_on_disk():
    arrays = {"status": np.arange(5, dtype=np.int64), "plan": np.arange(15.0).reshape(5, 3),
              "ok": np.array([True, False, True, True, False]), "unset": np.array([None] * 5, dtype=object)}
    s = SeriesStore.of(arrays)
    assert set(s) == set(arrays) and s["unset"] is arrays["unset"]
    for key, v in arrays.items():
        np.testing.assert_array_equal(s[key], v)
        assert s[key].dtype == v.dtype and s[key].shape == v.shape
    with pytest.raises(ValueError, match="lengths"):
        SeriesStore.of({"a": np.zeros(3), "b": np.zeros(4)})
