"""The GAHAM loop and its stability margins built from the model's transfer functions
with python-control's own operations (no code of orchestration.studies.tuning):

  G(z) = k z^-1 / (1 + a1 z^-1 + a2 z^-2 + a3 z^-3)   eq. (10) linearized at slope k
  C(z) = P + I/s + D N s / (s + N), discretized by python-control's Tustin transform
         (the integral (Ts/2)(1 + z^-1)/(1 - z^-1) and the filtered derivative of eq. (23))
  L(z) = C(z) G(z), negative unit feedback.

Gain margins from control.stability_margins (the factors at the phase crossovers, and at z = -1, which it leaves out; a lower
factor below 1e-6, -120 dB, is the integrator's crossing as w -> 0 and is no margin), delay margin = min over gain crossovers of phase margin / crossover frequency; closed-loop
stability from the poles of control.feedback."""
import math
import warnings

import control as ct
import numpy as np

TS = 0.012


def loop(a, k, gains, ts=TS):
    a1, a2, a3 = a
    P, I, D, N = (float(g) for g in gains)
    s = ct.tf("s")
    C = ct.sample_system(P + I / s + D * N * s / (s + N), ts, method="tustin")
    G = ct.tf([k, 0.0, 0.0], [1.0, a1, a2, a3], ts)
    return C * G


def stable(L):
    return bool(np.all(np.abs(ct.poles(ct.feedback(L, 1))) < 1.0))


def delayed(L, samples):
    """L with `samples` more samples of delay in the loop."""
    return L * ct.tf([1.0], [1.0] + [0.0] * samples, L.dt) if samples else L


def gain_margin_db(up, lo):
    """The smaller of the two gain margins in dB (inf: none)."""
    return min(20 * math.log10(up) if math.isfinite(up) else math.inf, -20 * math.log10(lo) if lo > 0 else math.inf)


def margins(L):
    """(gm_up, gm_lo, dm_s): the smallest gain factor above 1 and the largest below 1 that
    bring the loop to -1 (inf / 0 when none), and the delay margin in s (inf: no crossover)."""
    with warnings.catch_warnings():  # its fallback to the frequency response is fine here
        warnings.simplefilter("ignore", UserWarning)
        gm, pm, _, _, wgc, _ = ct.stability_margins(L, returnall=True)
    gms = [float(g) for g in np.atleast_1d(gm) if np.isfinite(g) and g > 1e-6]
    nyq = complex(L(-1.0))  # a crossing at the Nyquist rate, z = -1, which stability_margins leaves out
    if abs(nyq.imag) < 1e-9 * max(1.0, abs(nyq)) and nyq.real < 0:
        gms.append(-1.0 / nyq.real)
    up = min([g for g in gms if g > 1], default=math.inf)
    lo = max([g for g in gms if g < 1], default=0.0)
    dms = [(math.radians(p) % (2 * math.pi)) / w
           for p, w in zip(np.atleast_1d(pm), np.atleast_1d(wgc)) if np.isfinite(p) and w > 0]
    return up, lo, min(dms, default=math.inf)
