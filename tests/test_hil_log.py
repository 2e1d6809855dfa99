"""The HIL loop's control log (pcs.hil.log, issue 14 item 5): numpy buffers, numpy's types, long logs on disk."""

import numpy as np
import pytest


def test_the_log_keeps_numpy_buffers_with_the_types_of_one_array_and_goes_to_disk_when_long(monkeypatch):
    """Issue 14, item 5: the log records into growing numpy buffers (no object per step); its arrays have
    the dtypes and shapes of one array of the steps' values (an int that later meets a float becomes float),
    and a log past IN_MEMORY_MAX_STEPS is handed over on disk with the same values."""
    import pcs.hil.log as L
    from pcs.plant.series import SeriesStore

    log = L.ControlLog()
    rows = []
    for k in range(150):  # past the first buffer's 64 rows and its doubling
        extra = {"DACP_bias_W": k if k < 70 else k + 0.5, "speed_preview_kmh": np.full(3, float(k))}
        log.record(0.1 * k, **extra)
        rows.append(extra)
    a = log.arrays()
    ref = np.asarray([r["DACP_bias_W"] for r in rows])
    assert a["DACP_bias_W"].dtype == ref.dtype == np.float64
    np.testing.assert_array_equal(a["DACP_bias_W"], ref)
    assert a["speed_preview_kmh"].shape == (150, 3)
    with pytest.raises(ValueError, match="shape"):
        log.record(15.0, DACP_bias_W=1.0, speed_preview_kmh=np.zeros(4))
    monkeypatch.setattr(L, "IN_MEMORY_MAX_STEPS", 100)
    d = log.arrays()
    assert isinstance(d, SeriesStore)
    for key in a:
        np.testing.assert_array_equal(d[key], a[key], err_msg=key)
        assert d[key].dtype == a[key].dtype
