"""Give freed C heap back to the system (issue 14, item 5: bounded resources).

glibc keeps the memory that ``free`` returns inside the process: below its
mmap threshold (which grows to the size of the largest block freed, up to
32 MB) a freed block stays in the heap, and the heap shrinks only from its
top.  A long run frees a lot of it at a few known points (CoolProp's table
loader, the end of a closed loop, whose control log and series buffers are
then copied into their final arrays), so those points call
:func:`release_freed_heap`.  Measured on this machine: 197 -> 152 MB after
CoolProp's R-134a tables load, 208 -> 177 MB after a 10-hour closed loop.
"""

import ctypes
import ctypes.util

__all__ = ["release_freed_heap"]

_TRIM = {}


def release_freed_heap():
    """``malloc_trim(0)``: return the C heap's free pages to the system; a no-op without glibc."""
    if "fn" not in _TRIM:
        name = ctypes.util.find_library("c")
        try:
            fn = ctypes.CDLL(name).malloc_trim if name else None
        except (OSError, AttributeError):
            fn = None
        if fn is not None:
            fn.argtypes = [ctypes.c_size_t]
            fn.restype = ctypes.c_int
        _TRIM["fn"] = fn
    if _TRIM["fn"] is not None:
        _TRIM["fn"](0)
