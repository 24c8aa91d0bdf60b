"""Poles of the paper's AVSA models and what they mean.

    .venv/bin/python -m orchestration.studies.avsa_poles

Table 1 (Hammerstein, linear part 1 + a1 q^-1 + a2 q^-2 + a3 q^-3 at Ts = 12 ms):
z-plane poles, published and integrator-corrected (a3 := -(1 + a1 + a2)).
eq. 5 (G_i(s)): s-plane poles, zeros and DC gain, plus the z = exp(s Ts) the
poles map to. Written from the paper's printed coefficients; numpy and
python-control only. The output is quoted in c_src/models/AVSAPlant/README.md.
"""
import control
import numpy as np

TS = 0.012
TABLE1_A = {1: (-2.51, 2.17, -0.655), 2: (-2.22, 1.65, -0.432), 3: (-2.25, 1.67, -0.423),
            4: (-2.03, 1.3, -0.268), 5: (-1.94, 1.17, -0.234)}
EQ5 = {1: ([-1.123, 286.2, -6.791e4], [1, 30.46, 5278, 69.71]),
       2: ([3.614, -789.1, -2.896e4], [1, 131.7, 3298, -197.7]),
       3: ([-6.343, -1.501, -0.9888], [1, 0.3916, 0.024, 9.344e-3]),
       4: ([-6.5, -3.805], [1, 0.1177, 7.663e-4]),
       5: ([-5.696, -2.66], [1, 0.1241, 3.707e-8])}


def fmt(z):
    if abs(z.imag) < 1e-12:
        return f"{z.real:.6g}"
    return f"{z.real:.6g}{z.imag:+.6g}j"


def meaning_z(p):
    r = abs(p)
    if abs(p.imag) > 1e-12:
        return (f"|z| = {r:.4f}, {np.angle(p) / (2 * np.pi * TS):.2f} Hz, "
                f"decays in {-TS / np.log(r):.3f} s" if r < 1 else f"|z| = {r:.4f}: growing oscillation")
    if abs(p.real - 1) < 1e-12:
        return "exactly on z = 1: an integrator (angle = integral of speed)"
    if p.real > 1:
        return f"OUTSIDE the unit circle: grows x{p.real ** (1 / TS):.3f} per s (doubling {TS * np.log(2) / np.log(p.real):.1f} s)"
    return f"time constant {-TS / np.log(p.real):.3f} s" + (" (near-integrator)" if p.real > 0.95 else "")


def meaning_s(p):
    if abs(p.imag) > 1e-12:
        zeta = -p.real / abs(p)
        return f"wn = {abs(p):.4g} rad/s, damping {zeta:.3g}"
    if p.real > 0:
        return f"UNSTABLE: grows with time constant {1 / p.real:.3g} s"
    if abs(p.real) < 1e-6:
        return "practically an integrator (time constant {:.3g} s)".format(-1 / p.real)
    return f"time constant {-1 / p.real:.4g} s"


def hammerstein_report():
    lines = ["Table 1 linear parts, z-plane poles (Ts = 12 ms)"]
    for variant in ("published", "integrator_corrected"):
        lines.append(f"  {variant}:")
        for dv, (a1, a2, a3) in TABLE1_A.items():
            if variant == "integrator_corrected":
                a3 = -(1 + a1 + a2)
            poles = sorted(np.roots([1, a1, a2, a3]), key=lambda z: -abs(z))
            lines.append(f"    dV={dv}: 1+a1+a2+a3 = {1 + a1 + a2 + a3:+.4f}")
            for p in poles:
                if p.imag < -1e-12:
                    continue
                lines.append(f"      z = {fmt(p):<22} {meaning_z(p)}")
    return lines


def linear_report():
    lines = ["eq. 5 G_i(s): poles, zeros, DC gain (deg/V)"]
    for i, (num, den) in EQ5.items():
        g = control.tf(num, den)
        poles = sorted(g.poles(), key=lambda p: -p.real)
        zeros = g.zeros()
        dc = num[-1] / den[-1]
        lines.append(f"  G{i}: DC gain {dc:.4g} deg/V, zeros " + ", ".join(fmt(z) for z in zeros))
        for p in poles:
            if p.imag < -1e-12:
                continue
            lines.append(f"      s = {fmt(p):<24} {meaning_s(p)}; z = exp(s Ts) = {fmt(np.exp(p * TS))}")
    return lines


def main():
    print("\n".join(hammerstein_report() + [""] + linear_report()))


if __name__ == "__main__":
    main()
