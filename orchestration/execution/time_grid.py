"""The communication points t_k of a run, and the step h_k = t_k+1 - t_k
each doStep gets.

Importers differ in the last bit of t_k, and a closed loop carries that bit:
- "product" (the default): t_k = start + k * step in double arithmetic, as
  fmpy's simulate_fmu (and so fmutool's container run in it) computes it;
  h_k is then passed as `step`.
- "decimal": t_k is the double nearest to the exact value, with start and step
  read as the decimals they were written as (0.012 is 12/1000, not the binary
  double near it); computed in integers and rounded once, so it never drifts
  and equals what an integer-nanosecond master (libcosim) hands its FMUs.
  h_k = t_k+1 - t_k is exact (Sterbenz) and may differ from `step` in the
  last bit, as it does in libcosim.
"""

from fractions import Fraction
from math import gcd


def time_grid(start, step, kind="product"):
    """A function k -> t_k."""
    if kind == "product":
        return lambda k: start + k * step
    s, h = Fraction(repr(float(start))), Fraction(repr(float(step)))
    den = s.denominator * h.denominator // gcd(s.denominator, h.denominator)
    a, b = s.numerator * (den // s.denominator), h.numerator * (den // h.denominator)
    grid = lambda k: (a + k * b) / den  # noqa: E731 (int / int: correctly rounded)
    grid.exact = (a, b, den)  # for the compiled loop (c_loop.py)
    return grid
