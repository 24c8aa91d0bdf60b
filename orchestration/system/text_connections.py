"""Connections of String and Binary variables: checked here, exchanged by
execution/text_links.py, apart from the numeric connections (no value pool,
no schedule entry), so systems without them run exactly as before.

A text value is passed on as it is: same type at both ends (String ->
String, across FMI 2 and 3; Binary -> Binary, FMI 3), scalar, no
gain/offset, no conversion, no delay."""

from ..errors import CosimError

TEXT = ("String", "Binary")


def is_text(var):
    return var.family in TEXT


def check_text_connection(c, src, dst, make):
    """The Connection of config connection c between src and dst (one of them
    a String or Binary), made by make(), or CosimError saying why not."""
    where, names = str(c.loc), f"{c.src_name} -> {c.dst_name}"
    for name, var in ((c.src_name, src), (c.dst_name, dst)):
        if var.is_array:
            raise CosimError(where, f"cannot connect '{name}': it is an FMI 3 {var.fmi_type} array",
                             "connect scalar String or Binary variables")
    if src.family != dst.family:
        raise CosimError(where, f"type mismatch: {c.src_name} is {src.fmi_type}, {c.dst_name} is {dst.fmi_type}",
                         "connect a String output to a String input, a Binary output to a Binary input")
    refused = [what for what, given in (("gain/offset", c.transformed), ("convert", getattr(c, "convert", False)),
                                        (f"delay = {c.delay}", c.delay)) if given]
    if refused:
        raise CosimError(where, f"{' and '.join(refused)} given on a {src.family} connection ({names})",
                         f"a {src.family} value is passed on unchanged: remove {' and '.join(refused)}")
    return make()
