"""Plant-rate series of a long run, kept on disk instead of in memory.

Issue 14, item 5 (bounded resources): a 10-hour cycle at the 0.1 s plant
step is 360,000 steps of 20 signals, 58 MB per controller, and the
post-processing (summary, time-series file, figures) reads each signal many
times.  :class:`SeriesStore` keeps a run's signals in one column-major file
of doubles in the system's temporary folder, written a block of steps at a
time while the run goes on.  The file is unlinked as soon as it is open, so
nothing is left behind however the process ends; the space is freed when
the store is closed or collected.

Reading ``store[name]`` maps that one signal read-only (a ``numpy.memmap``);
its pages count in the process's memory only while the array (or a view of
it) is alive, so a reader that walks the signals one at a time, or a block
of steps at a time, holds a few MB whatever the run's length.
"""

import os
import tempfile
from collections.abc import MutableMapping

import numpy as np

__all__ = ["SeriesStore"]


class SeriesStore(MutableMapping):
    """Signals ``names`` of ``n`` steps each, in an unlinked temporary file (one contiguous segment per
    signal).

    Parameters
    ----------
    names : sequence of str
        The signals (the file's columns, in order).
    n : int
        Steps per signal.
    layout : dict, optional
        ``{name: (dtype, shape of one step)}`` of the signals that are not float64 scalars.

    Notes
    -----
    Keys assigned after the run (``store[key] = array``) are kept in memory
    beside the file's; the file's signals are read-only.  A store pickles as a
    plain dict of arrays (it is read whole).
    """

    def __init__(self, names, n, layout=None):
        self.n = int(n)
        # (offset in bytes, dtype, shape of one step) per signal, in the file's order: float64 scalars unless
        # ``layout`` says
        layout = layout or {}
        self._col = {}
        offset = 0
        for name in names:
            dtype, shape = layout.get(name, (np.float64, ()))
            dtype = np.dtype(dtype)
            self._col[name] = (offset, dtype, tuple(shape))
            offset += self.n * int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        self._extra = {}
        fd, path = tempfile.mkstemp(prefix="pcs-series-", suffix=".bin")
        try:
            os.unlink(path)
            self._fh = os.fdopen(fd, "w+b")
        except BaseException:
            os.close(fd)
            raise
        self._fh.truncate(offset)

    @classmethod
    def of(cls, arrays):
        """A store holding ``arrays`` (``{name: array}``, the same first dimension, any dtype and shape)."""
        arrays = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
        n = {v.shape[0] for v in arrays.values()}
        if len(n) > 1:
            raise ValueError(f"SeriesStore.of: the arrays have {len(n)} different lengths")
        # arrays of Python objects (a field a backend left None) have no bytes to store: they stay in memory
        on_disk = {k: v for k, v in arrays.items() if not v.dtype.hasobject}
        store = cls(on_disk, n.pop() if n else 0, {k: (v.dtype, v.shape[1:]) for k, v in on_disk.items()})
        for k, v in on_disk.items():
            store._write(v.tobytes(), store._col[k][0])
        for k, v in arrays.items():
            if v.dtype.hasobject:
                store[k] = v
        return store

    def _write(self, data, offset):
        """All of ``data`` at ``offset`` (``os.pwrite`` may write less than asked: a full disk raises)."""
        fd = self._fh.fileno()
        view = memoryview(data)
        while view:
            done = os.pwrite(fd, view, offset)
            if done <= 0:
                raise OSError(f"SeriesStore: nothing written at byte {offset} of the series file (disk full?)")
            view = view[done:]
            offset += done

    def write_block(self, start, block):
        """Write steps ``start .. start + block.shape[1] - 1`` of every signal from ``block`` (rows: signals;
        float64 scalar signals only)."""
        block = np.ascontiguousarray(block, dtype=np.float64)
        if block.shape[0] != len(self._col) or start < 0 or start + block.shape[1] > self.n:
            raise ValueError(f"SeriesStore.write_block: block {block.shape} at step {start} does not fit "
                             f"{len(self._col)} signals x {self.n} steps")
        for j, (name, (offset, dtype, shape)) in enumerate(self._col.items()):
            if dtype != np.float64 or shape:
                raise ValueError(f"SeriesStore.write_block: {name!r} is not a float64 scalar signal")
            self._write(block[j].tobytes(), offset + start * 8)

    def __getitem__(self, name):
        if name in self._extra:
            return self._extra[name]
        offset, dtype, shape = self._col[name]
        if self.n == 0 or 0 in shape:
            return np.empty((self.n,) + shape, dtype=dtype)
        return np.memmap(self._fh, dtype=dtype, mode="r", offset=offset, shape=(self.n,) + shape)

    def __setitem__(self, name, value):
        if name in self._col:
            raise KeyError(f"SeriesStore: {name!r} is a recorded signal (read-only)")
        self._extra[name] = value

    def __delitem__(self, name):
        del self._extra[name]

    def __iter__(self):
        yield from self._col
        yield from self._extra  # (never a recorded signal's name: __setitem__)

    def __len__(self):
        return len(self._col) + len(self._extra)

    def __contains__(self, name):
        return name in self._col or name in self._extra

    def close(self):
        """Free the file's space (the arrays read from it stay valid while they live)."""
        self._fh.close()

    def __reduce__(self):
        return dict, ([(k, np.array(self[k])) for k in self],)
