"""String and Binary connections at run time (checked in
system/text_connections.py): at each communication point, after the numeric
values, each link gets its source's value and sets it at its input, in the
config's order. The value is never copied: the get call writes the FMU's
pointer (and, for a Binary, its size) into a buffer the set call reads, so
the input gets the bytes the output holds. Prepared only when a config has
such connections, as one Batch appended to the point's batches; the numeric
pools and the all-Real hot loop do not see them."""

import ctypes

from .fmi import Batch


def _calls(slave, kind, var, pointers, sizes):
    """The prepared fmiXGet/Set of one String or Binary variable sharing the
    buffers: a Batch entry (call, name, fail, after)."""
    vrs, one = (ctypes.c_uint * 1)(var.vr), ctypes.c_size_t(1)
    if var.family == "String":
        call, name = slave.calls.io(kind, "String", vrs, 1, pointers)
    else:  # Binary, FMI 3 only: fmi3Get/SetBinary(instance, vrs, nvr, sizes, values, nValues)
        name = f"fmi3{kind}Binary"
        call = slave.calls.prepared(name, vrs, one, sizes, pointers, one)
    return call, name, slave.failure, None


def text_links(connections, slaves):
    """One Batch passing every String/Binary connection once, or None."""
    if not connections:
        return None
    entries = []
    for c in connections:
        pointers, sizes = (ctypes.c_void_p * 1)(), (ctypes.c_size_t * 1)()
        entries.append(_calls(slaves[c.src_comp], "Get", c.src, pointers, sizes))
        entries.append(_calls(slaves[c.dst_comp], "Set", c.dst, pointers, sizes))
    return Batch((), entries)
