"""c_src/common/vsa_math.c (the exp, expm1, sin, cos and pow every numerical core
calls) against mpmath at 200 bits: the error in ulps of the correctly rounded
result, on dense samples of the arguments the models use and across the whole
double range, and the special values of C99 Annex F (the worst errors found are
printed; c_src/README.md has the figures). And that no FMU calls libm's instead."""
import math
import shutil

import numpy as np
import pytest

import mpmath  # requirements.txt: imported, so a missing one fails the suite instead of skipping it
from support import vsa_math_lib

BOUND_ULP = 0.75  # every result within 0.75 ulp of the exact value (below 1: faithful rounding)
INF, NAN = math.inf, math.nan


@pytest.fixture(scope="module")
def vm(tmp_path_factory):
    return vsa_math_lib.build(tmp_path_factory.mktemp("vsa_math"))


EXACT = {"exp": mpmath.exp, "expm1": mpmath.expm1, "sin": mpmath.sin, "cos": mpmath.cos,
         "pow": lambda x, y: mpmath.power(x, y)}


def ulp_errors(fn, args, so):
    """|computed - exact| in ulps of the exact value (subnormal grid below 2^-1022)."""
    mpmath.mp.prec = 200
    c_fn = getattr(so, f"vsa_{fn}")
    out = []
    for a in args:
        a = a if isinstance(a, tuple) else (a,)
        got = c_fn(*a)
        exact = EXACT[fn](*[mpmath.mpf(v) for v in a])
        if exact == 0:
            assert got == 0.0, (fn, a, got)
            out.append(0.0)
            continue
        e = max(int(mpmath.floor(mpmath.log(abs(exact), 2))), -1022)
        out.append(float(abs(mpmath.mpf(got) - exact) / mpmath.ldexp(1, e - 52)))
    return np.array(out)


RNG = np.random.default_rng(20261215)


def near_multiples_of_half_pi(n_max, count):
    """The doubles nearest to n pi/2: where the reduction cancels most bits."""
    mpmath.mp.prec = 200
    ns = np.unique(np.concatenate([np.arange(1, 200), RNG.integers(1, n_max, count)]))
    return [float(n * mpmath.pi / 2) for n in ns]


CASES = {
    # the models: exp(-Ts/tau), exp(-a h), exp(-pole h), matrix exponential scaling
    "exp, models [-50, 0]": ("exp", RNG.uniform(-50.0, 0.0, 6000)),
    "exp, whole range": ("exp", RNG.uniform(-745.0, 709.78, 4000)),
    "exp, small": ("exp", np.concatenate([-(10.0 ** RNG.uniform(-20, 0, 1500)), 10.0 ** RNG.uniform(-20, 0, 1500)])),
    "exp, subnormal results": ("exp", RNG.uniform(-745.1, -708.4, 1000)),
    # the exact estimator: expm1(-rho dt), rho dt >= 1e-9
    "expm1, models": ("expm1", -(10.0 ** RNG.uniform(-9, 2, 6000))),
    "expm1, [-40, 40]": ("expm1", RNG.uniform(-40.0, 40.0, 4000)),
    "expm1, small": ("expm1", np.concatenate([-(10.0 ** RNG.uniform(-17, 0, 1500)), 10.0 ** RNG.uniform(-17, 0, 1500)])),
    # joint angles, a period's phase, trajectories sin(w t + k pi/2) over long runs
    "sin, joint angles [-3.2, 3.2]": ("sin", RNG.uniform(-3.2, 3.2, 6000)),
    "sin, [0, 2 pi)": ("sin", RNG.uniform(0.0, 2 * math.pi, 3000)),
    "sin, w t up to 1e5": ("sin", RNG.uniform(-1e5, 1e5, 3000)),
    "sin, up to 2^50": ("sin", 10.0 ** RNG.uniform(-8, 15, 3000)),
    "sin, near n pi/2, n < 2^20": ("sin", near_multiples_of_half_pi(2 ** 20, 2000)),
    "cos, joint angles [-3.2, 3.2]": ("cos", RNG.uniform(-3.2, 3.2, 6000)),
    "cos, w t up to 1e5": ("cos", RNG.uniform(-1e5, 1e5, 3000)),
    "cos, up to 2^50": ("cos", 10.0 ** RNG.uniform(-8, 15, 3000)),
    "cos, near n pi/2, n < 2^20": ("cos", near_multiples_of_half_pi(2 ** 20, 2000)),
    # rk45's step control pow(err, -0.2); FlexibleJoint's pow(x, 1/i)
    "pow(err, -0.2)": ("pow", [(float(e), -0.2) for e in 10.0 ** RNG.uniform(-12, 8, 4000)]),
    "pow(x, 1/i)": ("pow", [(float(x), 1.0 / i) for x, i in zip(10.0 ** RNG.uniform(-3, 300, 3000),
                                                                   RNG.integers(1, 7, 3000))]),
    "pow, general": ("pow", [(float(x), float(y)) for x, y in zip(10.0 ** RNG.uniform(-300, 300, 3000),
                                                                   RNG.uniform(-1.0, 1.0, 3000))]),
    "pow, near 1, large y": ("pow", [(1.0 + float(d), float(y)) for d, y in zip(RNG.uniform(-1e-3, 1e-3, 1500),
                                                                               RNG.uniform(-5e5, 5e5, 1500))]),
    "pow, negative base, integer y": ("pow", [(-float(x), float(k)) for x, k in zip(RNG.uniform(0.01, 50, 1500),
                                                                                   RNG.integers(-40, 40, 1500))]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_within_one_ulp_of_mpmath(case, vm):
    fn, args = CASES[case]
    args = [a if isinstance(a, tuple) else float(a) for a in args]
    err = ulp_errors(fn, args, vm)
    worst = int(np.argmax(err))
    print(f"{case}: {len(err)} arguments, max {err.max():.3f} ulp (at {args[worst]!r}), "
          f"mean {err.mean():.3f}")
    assert err.max() < BOUND_ULP, (case, args[worst], err.max())


def same(a, b):
    """a and b the same double, NaN equal to NaN, -0 unequal to +0."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


SPECIAL = [
    ("exp", (NAN,), NAN), ("exp", (INF,), INF), ("exp", (-INF,), 0.0), ("exp", (0.0,), 1.0),
    ("exp", (-0.0,), 1.0), ("exp", (709.782712893384,), 1.7976931348622732e308), ("exp", (709.79,), INF),
    ("exp", (1000.0,), INF), ("exp", (-744.44,), 5e-324), ("exp", (-745.1332191019412,), 0.0), ("exp", (-745.14,), 0.0),
    ("exp", (-1000.0,), 0.0), ("exp", (5e-324,), 1.0),
    ("expm1", (NAN,), NAN), ("expm1", (INF,), INF), ("expm1", (-INF,), -1.0), ("expm1", (0.0,), 0.0),
    ("expm1", (-0.0,), -0.0), ("expm1", (5e-324,), 5e-324), ("expm1", (-5e-324,), -5e-324),
    ("expm1", (710.0,), INF), ("expm1", (-50.0,), -1.0), ("expm1", (1e-300,), 1e-300),
    ("sin", (NAN,), NAN), ("sin", (INF,), NAN), ("sin", (-INF,), NAN), ("sin", (0.0,), 0.0),
    ("sin", (-0.0,), -0.0), ("sin", (5e-324,), 5e-324), ("sin", (-1e-300,), -1e-300),
    ("cos", (NAN,), NAN), ("cos", (INF,), NAN), ("cos", (-INF,), NAN), ("cos", (0.0,), 1.0),
    ("cos", (-0.0,), 1.0), ("cos", (5e-324,), 1.0),
    ("pow", (NAN, 0.0), 1.0), ("pow", (1.0, NAN), 1.0), ("pow", (NAN, 1.0), NAN), ("pow", (2.0, NAN), NAN),
    ("pow", (-1.0, INF), 1.0), ("pow", (-1.0, -INF), 1.0), ("pow", (0.5, INF), 0.0), ("pow", (0.5, -INF), INF),
    ("pow", (2.0, INF), INF), ("pow", (2.0, -INF), 0.0), ("pow", (0.0, -3.0), INF), ("pow", (-0.0, -3.0), -INF),
    ("pow", (-0.0, -2.0), INF), ("pow", (-0.0, -0.5), INF), ("pow", (0.0, 3.0), 0.0), ("pow", (-0.0, 3.0), -0.0),
    ("pow", (-0.0, 2.0), 0.0), ("pow", (-0.0, 0.5), 0.0), ("pow", (-INF, -3.0), -0.0), ("pow", (-INF, -2.0), 0.0),
    ("pow", (-INF, 3.0), -INF), ("pow", (-INF, 2.0), INF), ("pow", (-INF, 0.5), INF), ("pow", (INF, -1.0), 0.0),
    ("pow", (INF, 0.5), INF), ("pow", (-2.0, 0.5), NAN), ("pow", (-2.0, 3.0), -8.0), ("pow", (-2.0, 2.0), 4.0),
    ("pow", (-2.0, -1.0), -0.5), ("pow", (2.0, 1024.0), INF), ("pow", (2.0, -1074.0), 5e-324),
    ("pow", (2.0, -1080.0), 0.0), ("pow", (-2.0, -1075.0 - 2.0), -0.0), ("pow", (10.0, 308.0), 1e308),
    ("pow", (1e300, 1e300), INF), ("pow", (1e-300, 1e300), 0.0), ("pow", (-3.0, 2.0 ** 60), INF),
    ("pow", (4.0, 0.5), 2.0), ("pow", (1.0 + 2 ** -52, 2.0 ** 62), INF),
]


@pytest.mark.parametrize("fn,args,expected", SPECIAL, ids=[f"{f}{a}" for f, a, _ in SPECIAL])
def test_special_values_follow_c99_annex_f(fn, args, expected, vm):
    got = getattr(vm, f"vsa_{fn}")(*args)
    assert same(got, expected), (fn, args, got, expected)


def test_sin_and_cos_stay_in_range_and_deterministic_beyond_2_pow_50(vm):
    """No phase information is left there (an ulp of x is >= 0.25 rad): the result
    must only be a number in [-1, 1], the same for the same x."""
    for x in [2.0 ** 50, 1e16, 1e100, 1e300, 1.7976931348623157e308, -1e200]:
        s, c = vm.vsa_sin(x), vm.vsa_cos(x)
        assert -1.0 <= s <= 1.0 and -1.0 <= c <= 1.0, (x, s, c)
        assert same(s, vm.vsa_sin(x)) and same(-s, vm.vsa_sin(-x)) and same(c, vm.vsa_cos(-x))


LIBM_TRANSCENDENTALS = {"sin", "cos", "tan", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "pow",
                        "atan", "atan2", "asin", "acos", "sinh", "cosh", "tanh", "hypot", "cbrt"}


def _imported_symbols(lib):
    import subprocess
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(lib)], capture_output=True, text=True,
                        check=True).stdout
    return {line.split()[-1].split("@")[0] for line in nm.splitlines() if line.strip()}


def test_the_batch_evaluator_calls_no_libm_transcendental_either(tmp_path):
    """The tuning's batch evaluator runs the FMUs' cores: the same functions."""
    if shutil.which("nm") is None:
        pytest.skip("nm not found: install the Debian package binutils")
    from orchestration.studies.tuning import batch
    lib = tmp_path / "libpidbatch.so"
    batch.build(lib)
    assert not _imported_symbols(lib) & LIBM_TRANSCENDENTALS


@pytest.mark.parametrize("fmi", [2, 3])
def test_no_fmu_calls_the_platform_libm_for_transcendentals(fmi, tmp_path):
    """One source of truth: a core that called libm's sin or exp again would give
    other bits on Windows and in the firmware. Their host binaries import none."""
    import zipfile
    from support.fmu_harness import FMU_DIR
    if shutil.which("nm") is None:
        pytest.skip("nm not found: install the Debian package binutils")
    folder = FMU_DIR if fmi == 2 else FMU_DIR / "fmi3"
    fmus = sorted(folder.glob("*.fmu"))
    assert fmus, f"no FMUs in {folder}: run make fmus"
    for fmu in fmus:
        member = f"binaries/{'linux64' if fmi == 2 else 'x86_64-linux'}/{fmu.stem}.so"
        lib = tmp_path / f"{fmu.stem}-{fmi}.so"
        with zipfile.ZipFile(fmu) as z:
            lib.write_bytes(z.read(member))
        imported = _imported_symbols(lib)
        assert not imported & LIBM_TRANSCENDENTALS, (fmu.name, sorted(imported & LIBM_TRANSCENDENTALS))
