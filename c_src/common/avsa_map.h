/* avsa_map.h - stiffness <-> voltage difference (eq. 4) and the one rule that
 * turns the SISO input (u, dV) into the two motor voltages (V1, V2) and back.
 *
 * The PID scheduler calls the forward direction (avsa_dv_from_stiffness,
 * avsa_split); the AVSA plant the inverse (avsa_combine,
 * avsa_stiffness_from_dv). Plain C, no FMI.
 *
 * The rule, from section 3.1/3.2 of the paper: "when the input voltage was
 * positive (CCW direction for the link), dV = V1 - V2 was applied. Conversely,
 * when the input voltage was negative (CW), dV = V2 - V1 [...] Once the voltage
 * difference was set, one of the voltages could be obtained from the other one.
 * With this definition, only one input voltage was applied." So the single
 * input voltage u IS the voltage of the motor that leads (motor 1 for u >= 0,
 * motor 2 for u < 0), and the other motor gets dV less:
 *
 *   u >= 0:  V1 = u,        V2 = u - dV      (V1 - V2 = dV)
 *   u <  0:  V2 = -u = |u|, V1 = |u| - dV    (V2 - V1 = dV)
 *
 * This matches the paper's example (4 V / 1 V and 5 V / 2 V: same dV = 3 V and
 * stiffness, the 5 V set faster: speed follows u) and its dead zone: the
 * Hammerstein statics are flat for |u| < 2.7 V, the threshold below which one
 * gearbox does not turn, i.e. u is one motor's voltage. Each V is in that
 * motor's own pulling direction (positive tensions its tendon).
 */
#ifndef AVSA_MAP_H
#define AVSA_MAP_H

typedef enum {
    AVSA_CW = 0, /* desired/actual link position CW (positive) */
    AVSA_CCW = 1 /* otherwise */
} AvsaBranch;

/* A dV(S) cubic c[0] S^3 + c[1] S^2 + c[2] S + c[3] (eq. 4's form; an identified
 * stiffness map has the same form). */
double avsa_cubic(const double c[4], double S);

/* eq. (4): the voltage difference (V) that gives stiffness S (N.m/rad). */
double avsa_dv_from_stiffness(AvsaBranch branch, double S);

/* The inverse of eq. (4): the stiffness (N.m/rad) that dV (V) gives. Both
 * cubics are strictly increasing on the whole real line (their derivatives
 * have no real roots), so the inverse is unique for every dV; it is solved to
 * full double precision (safeguarded Newton). The published range is
 * S = 5..50 N.m/rad (CW dV 0.39..4.32 V, CCW 0.97..5.72 V); outside it eq. 4 is
 * extrapolated and the result can be below 5 or even negative. */
double avsa_stiffness_from_dv(AvsaBranch branch, double dV);

/* Forward rule (PID scheduler): u is clamped to [-v_max, v_max] and dV to
 * [0, v_max], so |V1|, |V2| <= v_max. Returns 0, or 1 if anything was clamped. */
int avsa_split(double u, double dV, double v_max, double *V1, double *V2);

/* Inverse rule (plant): the leading motor is the one with the higher voltage
 * (motor 1 on a tie: dV = 0 carries no direction), u = V1 if motor 1 leads,
 * u = -V2 if motor 2 leads, dV = |V1 - V2|.
 * Round trip: avsa_combine(avsa_split(u, dV)) gives u back bit for bit and dV
 * to within the one rounding of the subtraction in avsa_split (<= half an ulp
 * of |u|, 8.9e-16 V at 12 V); dV = 0 with u < 0 comes back as u > 0 (no
 * direction). Pairs with both voltages negative are outside what avsa_split
 * produces and are read by the same rule. */
void avsa_combine(double V1, double V2, double *u, double *dV);

#endif
