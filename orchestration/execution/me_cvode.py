"""SUNDIALS CVODE, as fmpy bundles it (fmpy.sundials), integrating the
continuous states of one model exchange FMU: the right-hand side and the
event indicators are the FMU's own functions, called through its FmiCalls.

The solver holds no model: f(t, x) sets the FMU's time and states and reads
its derivatives; g(t, x) reads its event indicators, whose sign changes CVODE
locates (root finding). A system with no continuous state gets one dummy
state of derivative 0, as fmpy does, so time events and event indicators
that depend on time alone still work."""

import ctypes

import numpy as np
from fmpy.sundials.cvode import CV_ADAMS
from fmpy.sundials import (CV_BDF, CV_NORMAL, CV_ROOT_RETURN, CV_SUCCESS, CVode, CVodeCreate,
                           CVodeFree, CVodeGetRootInfo, CVodeInit, CVodeReInit, CVodeRootInit, CVodeSetLinearSolver,
                           CVodeSetMaxNumSteps, CVodeSetMaxStep, CVodeSetNoInactiveRootWarn, CVodeSVtolerances,
                           CVRhsFn, CVRootFn, N_VNew_Serial, NV_DATA_S, SUN_COMM_NULL, SUNContext,
                           SUNContext_Create, SUNContext_PushErrHandler, SUNDenseMatrix, SUNErrHandlerFn,
                           SUNLinSol_Dense, realtype)

from fmpy.sundials.libraries import sundials_cvode, sundials_sunmatrixdense
from fmpy.sundials.sundials_matrix import SUNMatrix
from fmpy.sundials.sundials_nvector import N_Vector

METHODS = {"cvode-bdf": CV_BDF, "cvode-adams": CV_ADAMS}
# bound here: fmpy's bindings leave out the Jacobian callback
CVLsJacFn = ctypes.CFUNCTYPE(ctypes.c_int, realtype, N_Vector, N_Vector, SUNMatrix, ctypes.c_void_p,
                             N_Vector, N_Vector, N_Vector)
CVodeSetJacFn = sundials_cvode.CVodeSetJacFn
CVodeSetJacFn.argtypes, CVodeSetJacFn.restype = [ctypes.c_void_p, CVLsJacFn], ctypes.c_int
SUNDenseMatrix_Data = sundials_sunmatrixdense.SUNDenseMatrix_Data
SUNDenseMatrix_Data.argtypes, SUNDenseMatrix_Data.restype = [SUNMatrix], ctypes.POINTER(realtype)
MAX_NUM_STEPS = 500  # internal steps per call before CVODE gives up (CVODE's default, and fmpy's)

# CVODE's return flags that mean "this method cannot pass here" (too much work,
# error test or convergence failures): a stiff system under a non-stiff method,
# or tolerances too tight for the method
STIFF_FLAGS = {-1: "too much work (more than %d internal steps in one call)" % MAX_NUM_STEPS,
               -3: "repeated error test failures", -4: "repeated convergence failures"}


class SolverFailure(Exception):
    """CVODE failed; cause says how, flag is CVODE's return flag."""

    def __init__(self, cause, flag, time=None):
        super().__init__(cause)
        self.cause, self.flag, self.time = cause, flag, time  # time: how far the solver got


class Cvode:
    """fmu: a ModelFunctions (me_slave.py) of the instance. nx, nz: numbers
    of continuous states and event indicators. opts: MeOptions."""

    def __init__(self, fmu, nx, nz, t0, opts, default_max_step):
        self.fmu = fmu
        self.dummy = nx == 0
        self.nx, self.nz = (1 if self.dummy else nx), nz
        self.ctx = SUNContext()
        self._check(SUNContext_Create(SUN_COMM_NULL, ctypes.byref(self.ctx)), "SUNContext_Create")
        self.x = N_VNew_Serial(self.nx, self.ctx)
        self.abstol = N_VNew_Serial(self.nx, self.ctx)
        self.px = NV_DATA_S(self.x)
        self.x_np = np.ctypeslib.as_array(self.px, (self.nx,))
        self.atol_np = np.ctypeslib.as_array(NV_DATA_S(self.abstol), (self.nx,))
        self.rtol, self.atol = opts.rtol, opts.atol
        self.roots = np.zeros(max(nz, 1), dtype=np.int32)
        self.p_roots = np.ctypeslib.as_ctypes(self.roots)
        self.error = None
        self._load_states()
        self.mem = CVodeCreate(METHODS[opts.solver], self.ctx)
        # kept as members: CVODE holds the C pointers of these ctypes callbacks
        self.f_, self.g_ = CVRhsFn(self._f), CVRootFn(self._g)
        self.err_ = SUNErrHandlerFn(self._error_handler)
        self._check(CVodeInit(self.mem, self.f_, t0, self.x), "CVodeInit")
        self._check(CVodeSVtolerances(self.mem, self.rtol, self.abstol), "CVodeSVtolerances")
        self._check(CVodeRootInit(self.mem, nz, self.g_), "CVodeRootInit")
        self.A = SUNDenseMatrix(self.nx, self.nx, self.ctx)
        self.LS = SUNLinSol_Dense(self.x, self.A, self.ctx)
        self._check(CVodeSetLinearSolver(self.mem, self.LS, self.A), "CVodeSetLinearSolver")
        if opts.jacobian == "fmu" and not self.dummy:
            self.jac_ = CVLsJacFn(self._jacobian)
            self._check(CVodeSetJacFn(self.mem, self.jac_), "CVodeSetJacFn")
        max_step = opts.max_step if opts.max_step is not None else default_max_step
        self._check(CVodeSetMaxStep(self.mem, max_step if max_step is not None else 0.0), "CVodeSetMaxStep")
        self._check(CVodeSetMaxNumSteps(self.mem, MAX_NUM_STEPS), "CVodeSetMaxNumSteps")
        self._check(CVodeSetNoInactiveRootWarn(self.mem), "CVodeSetNoInactiveRootWarn")
        self._check(SUNContext_PushErrHandler(self.ctx, self.err_, None), "SUNContext_PushErrHandler")
        self._tret = realtype(0.0)
        self._p_tret = ctypes.byref(self._tret)

    def _check(self, flag, what):
        if flag != CV_SUCCESS:
            raise SolverFailure(f"{what} returned {flag}", flag)

    def _load_states(self):
        """x and the absolute tolerances from the FMU's states and nominals."""
        if self.dummy:
            self.x_np[:] = 0.0
            self.atol_np[:] = 1.0
            return
        self.fmu.get_x(self.px)
        if self.atol is not None:
            self.atol_np[:] = self.atol
        else:  # rtol x nominal, as fmpy's CVodeSolver does
            self.fmu.get_nominals(NV_DATA_S(self.abstol))
            self.atol_np *= self.rtol

    def _error_handler(self, line, func, file, msg, code, user_data, ctx):
        self.error = (msg or b"").decode("utf-8", "replace")

    def _f(self, t, y, ydot, user_data):
        fmu = self.fmu
        if fmu.set_time(t) > 1:
            return -1
        if self.dummy:
            NV_DATA_S(ydot)[0] = 0.0
            return 0
        if fmu.set_x(NV_DATA_S(y)) > 1 or fmu.get_dx(NV_DATA_S(ydot)) > 1:
            return 1  # recoverable: CVODE retries with a smaller step (an FMU's Discard)
        return 0

    def _jacobian(self, t, y, fy, J, user_data, tmp1, tmp2, tmp3):
        """J = d(der x)/dx, column by column from the FMU's directional derivatives (column-major)."""
        fmu = self.fmu
        if fmu.set_time(t) > 1 or fmu.set_x(NV_DATA_S(y)) > 1:
            return -1
        return 0 if fmu.jacobian(SUNDenseMatrix_Data(J)) <= 1 else 1

    def _g(self, t, y, gout, user_data):
        fmu = self.fmu
        if fmu.set_time(t) > 1:
            return -1
        if not self.dummy and fmu.set_x(NV_DATA_S(y)) > 1:
            return -1
        return 0 if fmu.get_z(gout) <= 1 else -1

    def step(self, t_stop):
        """Integrate to t_stop or the first root before it: (time reached,
        whether an event indicator changed sign). The FMU is left at that
        time with those states."""
        flag = CVode(self.mem, t_stop, self.x, self._p_tret, CV_NORMAL)
        if flag < 0:
            cause = STIFF_FLAGS.get(flag) or f"CVODE flag {flag}"
            raise SolverFailure(f"{cause}" + (f" ({self.error})" if self.error else ""), flag, self._tret.value)
        t = self._tret.value
        self.fmu.set_time(t)
        if not self.dummy:
            self.fmu.set_x(self.px)
        return t, flag == CV_ROOT_RETURN

    def roots_found(self):
        CVodeGetRootInfo(self.mem, self.p_roots)
        return self.roots[:self.nz]

    def reset(self, t):
        """Restart at t from the FMU's states (after an event or an input that jumped)."""
        self._load_states()
        self._check(CVodeReInit(self.mem, t, self.x), "CVodeReInit")

    def close(self):
        if self.mem is not None:
            CVodeFree(ctypes.byref(ctypes.c_void_p(self.mem)))
            self.mem = None
