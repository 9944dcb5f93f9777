"""The two candidates for a compiled control step (issue 17, item 1), side by side.

- **C++** (what tskill ships): ``tactile_dsl.control.native_law``, nanobind on Eigen, built by
  scikit-build-core at install time; :class:`~tactile_dsl.control.impedance.ImpedanceController`
  calls it.
- **numba**: the same law written here for ``@njit(cache=True)``. numba's ``np.linalg`` needs
  SciPy's LAPACK, so the 7×7 Cholesky solve and the 6×6 symmetric eigen-decomposition (cyclic
  Jacobi) are written out; the rest follows ``native_law.cpp`` line by line, on the same
  parameter, memory and output arrays (the offsets the extension exports).

For each: the time of one control step, the model terms (M, the bias, J, the tip's pose)
included as the controller's dynamics give them (the compiled chain of
:mod:`tactile_dsl.control.chain_dynamics`: inside the C++ step, a call before the numba one),
interleaved over ``--repeats`` batches, medians; the numba
candidate's warm-up (its first call in a fresh process: a compile, or a cache load) and the
import of numba itself, each in a fresh process; and the agreement of the two on random
states (the largest relative difference of τ).

    pip install numba==0.68.1        # not a dependency of tskill
    .venv/bin/python benchmarks/law_candidates.py [--repeats 7] [--steps 5000]
"""

from __future__ import annotations

import argparse
import gc
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numba  # noqa: E402

from tactile_dsl.control import native_law as law  # noqa: E402

# the offsets, as numba globals (compile-time constants)
P_DT, P_ALPHA, P_KNS, P_DNS = law.PAR_DT, law.PAR_ALPHA_D, law.PAR_K_NS, law.PAR_D_NS
P_KP, P_KI, P_KD, P_ILIM, P_DELTA = (
    law.PAR_KP,
    law.PAR_KI,
    law.PAR_KD,
    law.PAR_INTEGRAL_LIMIT,
    law.PAR_DELTA_FRC,
)
P_STEP, P_IMPL, P_FIXD, P_EPS = (
    law.PAR_MAX_TORQUE_STEP,
    law.PAR_IMPLICIT,
    law.PAR_FIXED_DAMPING,
    law.PAR_LAMBDA_DAMPING,
)
P_LMT, P_LMR, P_K, P_KINV, P_D = (
    law.PAR_LAMBDA_MAX_T,
    law.PAR_LAMBDA_MAX_R,
    law.PAR_K,
    law.PAR_K_INV,
    law.PAR_D,
)
P_DS, P_TMAX = law.PAR_DAMPING_SCALE, law.PAR_TAU_MAX
M_INT, M_FILT, M_HFILT, M_HPREV, M_HJ = (
    law.MEM_INTEGRAL,
    law.MEM_FILTERED,
    law.MEM_HAVE_FILTERED,
    law.MEM_HAVE_PREV,
    law.MEM_HAVE_J_PREV,
)
M_CONS, M_TCL, M_RCL, M_NF = (
    law.MEM_CONSECUTIVE_NONFINITE,
    law.MEM_TORQUE_CLIPPED,
    law.MEM_RATE_CLIPPED,
    law.MEM_NONFINITE,
)
M_RATIO, M_DEM, M_RHO, M_FADE, M_FERR = (
    law.MEM_MAX_TORQUE_RATIO,
    law.MEM_MAX_STEP_DEMANDED,
    law.MEM_RHO,
    law.MEM_INERTIA_FADE,
    law.MEM_FORCE_ERROR,
)
M_TCLJ, M_RCLJ, M_TPREV, M_JPREV = (
    law.MEM_TORQUE_CLIPPED_JOINT,
    law.MEM_RATE_CLIPPED_JOINT,
    law.MEM_TAU_PREV,
    law.MEM_J_PREV,
)
O_TAU, O_TW, O_ERR = law.OUT_TAU, law.OUT_TWIST, law.OUT_ERROR


@numba.njit(cache=True)
def _jacobi_inverse_sqrt(sym: Any, out: Any) -> None:  # pragma: no cover - compiled
    """out = sym^-1/2 for a symmetric positive definite 6×6 ``sym`` (cyclic Jacobi)."""
    a = sym.copy()
    v = np.eye(6)
    for _sweep in range(50):
        off = 0.0
        for i in range(6):
            for j in range(i + 1, 6):
                off += a[i, j] * a[i, j]
        if off < 1e-30 * (a[0, 0] ** 2 + 1e-300):
            break
        for p in range(6):
            for q in range(p + 1, 6):
                if a[p, q] == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(6):
                    akp, akq = a[k, p], a[k, q]
                    a[k, p] = c * akp - s * akq
                    a[k, q] = s * akp + c * akq
                for k in range(6):
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k] = c * apk - s * aqk
                    a[q, k] = s * apk + c * aqk
                for k in range(6):
                    vkp, vkq = v[k, p], v[k, q]
                    v[k, p] = c * vkp - s * vkq
                    v[k, q] = s * vkp + c * vkq
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for k in range(6):
                acc += v[i, k] * v[j, k] / math.sqrt(a[k, k])
            out[i, j] = acc


@numba.njit(cache=True)
def _log3(R: Any, out: Any) -> None:  # pragma: no cover - compiled
    """pinocchio's log3 away from π (the controller's errors), the rotation renormalised."""
    c0 = R[:, 0] / math.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2 + R[2, 0] ** 2)
    c1 = R[:, 1] / math.sqrt(R[0, 1] ** 2 + R[1, 1] ** 2 + R[2, 1] ** 2)
    c2 = np.cross(c0, c1)
    c0 = np.cross(c1, c2)
    tr = c0[0] + c1[1] + c2[2]
    cosv = (tr - 1.0) / 2.0
    eps = 2.220446049250313e-16
    prec = eps ** (1.0 / 3.0)
    theta = math.acos(cosv) if tr <= 3.0 - prec else math.sqrt(2.0 * (1.0 - cosv) + eps * eps)
    a0, a1, a2 = (c1[2] - c2[1]) / 2.0, (c2[0] - c0[2]) / 2.0, (c0[1] - c1[0]) / 2.0
    n2 = a0 * a0 + a1 * a1 + a2 * a2
    t = theta / math.sin(theta) if theta >= prec else 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0
    out[0], out[1], out[2] = t * a0, t * a1, t * a2


@numba.njit(cache=True)
def numba_step(  # pragma: no cover - compiled
    par: Any,
    mem: Any,
    M: Any,
    bias: Any,
    J: Any,
    x: Any,
    R: Any,
    q: Any,
    dq: Any,
    x_d: Any,
    R_d: Any,
    v_d: Any,
    a_d: Any,
    f_d: Any,
    f_ext: Any,
    q_p: Any,
    ff: bool,
    out: Any,
) -> None:
    dt = par[P_DT]
    tw = J @ dq
    out[O_TW : O_TW + 6] = tw
    jp = mem[M_JPREV : M_JPREV + 42].reshape(6, 7)
    jd = np.zeros(6)
    if mem[M_HJ] != 0.0:
        jd = (tw - jp @ dq) * (1.0 / dt)
    jp[:, :] = J
    mem[M_HJ] = 1.0
    chol = np.zeros((7, 7))  # M = L Lᵀ (numba’s np.linalg would need SciPy’s LAPACK)
    for i in range(7):  # Cholesky M = L Lᵀ
        for j in range(i + 1):
            s = M[i, j]
            for k in range(j):
                s -= chol[i, k] * chol[j, k]
            chol[i, j] = math.sqrt(s) if i == j else s / chol[j, j]
    mj = np.empty((7, 6))  # M⁻¹ Jᵀ
    for c in range(6):
        y = np.empty(7)
        for i in range(7):
            s = J[c, i]
            for k in range(i):
                s -= chol[i, k] * y[k]
            y[i] = s / chol[i, i]
        for i in range(6, -1, -1):
            s = y[i]
            for k in range(i + 1, 7):
                s -= chol[k, i] * mj[k, c]
            mj[i, c] = s / chol[i, i]
    li = J @ mj
    for i in range(6):
        li[i, i] += par[P_EPS]
    ls = np.empty((6, 6))
    _jacobi_inverse_sqrt(li, ls)
    lam = ls @ ls
    fade = min(1.0, par[P_LMT] / max(lam[0, 0], lam[1, 1], lam[2, 2]))
    fade = min(fade, par[P_LMR] / max(lam[3, 3], lam[4, 4], lam[5, 5]))
    mem[M_FADE] = fade
    err = np.empty(6)
    err[:3] = x_d - x
    er = np.empty(3)
    _log3(R_d @ R.T, er)
    err[3:] = er
    derr = v_d - tw
    if par[P_FIXD] != 0.0:
        D = np.diag(par[P_D : P_D + 6].copy())
    else:
        D = ls * par[P_DS : P_DS + 36].reshape(6, 6)
    tns = (q_p - q) * par[P_KNS] - dq * par[P_DNS]
    u = a_d - jd
    if fade < 1.0:
        u *= fade
    u -= mj.T @ tns
    fx, fy, fz = f_d[0], f_d[1], f_d[2]
    fmag = math.sqrt(fx * fx + fy * fy + fz * fz)
    c = np.zeros(6)
    if par[P_IMPL] != 0.0:
        err += f_d * par[P_KINV : P_KINV + 6]
        ferr = 0.0
        if fmag > 1e-9:
            ferr = fmag - (fx * f_ext[0] + fy * f_ext[1] + fz * f_ext[2]) / fmag
        mem[M_RHO], mem[M_FERR] = 0.0, ferr
    elif fmag > 1e-9:
        nx, ny, nz = fx / fmag, fy / fmag, fz / fmag
        beyond = -(nx * err[0] + ny * err[1] + nz * err[2])
        delta = par[P_DELTA]
        rho = 1.0
        if beyond > 0.0:
            rho = (
                0.0 if beyond >= delta else 0.5 * (1.0 - math.cos(math.pi * (beyond / delta - 1.0)))
            )
        meas = nx * f_ext[0] + ny * f_ext[1] + nz * f_ext[2]
        out[O_ERR : O_ERR + 6] = err
        if not math.isfinite(meas):
            mem[M_NF] += 1.0
            mem[M_CONS] += 1.0
            mem[M_HJ] = 0.0
            for i in range(7):
                out[O_TAU + i] = mem[M_TPREV + i] if mem[M_HPREV] != 0.0 else 0.0
            return
        ferr = fmag - meas
        if rho > 0.5:
            integ = mem[M_INT] + par[P_KI] * ferr * dt
            lim = par[P_ILIM]
            mem[M_INT] = lim if integ > lim else (-lim if integ < -lim else integ)
        prev = mem[M_FILT] if mem[M_HFILT] != 0.0 else meas
        filt = prev + par[P_ALPHA] * (meas - prev)
        mem[M_FILT], mem[M_HFILT] = filt, 1.0
        dmeas = (filt - prev) / dt
        mag = rho * ((fmag if ff else 0.0) + par[P_KP] * ferr + mem[M_INT] - par[P_KD] * dmeas)
        c[:3] = mag / fmag
        c[3:] = rho if ff else 0.0
        mem[M_RHO], mem[M_FERR] = rho, ferr
    else:
        mem[M_INT], mem[M_HFILT] = 0.0, 0.0
        c[3:] = 1.0 if ff else 0.0
        mem[M_RHO], mem[M_FERR] = 1.0, 0.0
    out[O_ERR : O_ERR + 6] = err
    f = lam.T @ u + par[P_K : P_K + 6] * err + D.T @ derr + c * f_d
    tau = J.T @ f + tns + bias
    # the limits
    step = par[P_STEP]
    have_prev = mem[M_HPREV] != 0.0
    prev7 = mem[M_TPREV : M_TPREV + 7]
    largest = 0.0
    bad = False
    diff = tau - prev7
    if have_prev:
        for i in range(7):
            a = abs(diff[i])
            if math.isnan(a):
                bad = True
            elif a > largest:
                largest = a
        if not bad and largest > mem[M_DEM]:
            mem[M_DEM] = largest
        bad = bad or not largest < math.inf
    else:
        for i in range(7):
            if not math.isfinite(tau[i]):
                bad = True
    if bad:
        mem[M_NF] += 1.0
        mem[M_CONS] += 1.0
        mem[M_HJ] = 0.0
        for i in range(7):
            out[O_TAU + i] = prev7[i] if have_prev else 0.0
        return
    mem[M_CONS] = 0.0
    if have_prev and largest > step:
        mem[M_RCL] += 1.0
        for i in range(7):
            if abs(diff[i]) > step:
                mem[M_RCLJ + i] += 1.0
            tau[i] = prev7[i] + max(min(diff[i], step), -step)
    ratio = 0.0
    for i in range(7):
        r = abs(tau[i]) * (1.0 / par[P_TMAX + i])
        ratio = max(ratio, r)
    if ratio > 1.0:
        mem[M_TCL] += 1.0
        for i in range(7):
            m = par[P_TMAX + i]
            if abs(tau[i]) * (1.0 / m) > 1.0:
                mem[M_TCLJ + i] += 1.0
            tau[i] = max(min(tau[i], m), -m)
        ratio = 1.0
    mem[M_RATIO] = max(mem[M_RATIO], ratio)
    out[O_TAU : O_TAU + 7] = tau
    mem[M_TPREV : M_TPREV + 7] = tau
    mem[M_HPREV] = 1.0


def _controller() -> Any:
    from tactile_dsl.bench import PRESS_SKILL
    from tactile_dsl.control.impedance import ControllerInput, ImpedanceController
    from tactile_dsl.language.compiler import compile_skill
    from tactile_dsl.robot.panda import build_pinocchio
    from tactile_dsl.sim.table import READY_POSE

    skill = compile_skill(PRESS_SKILL, "<bench>")
    gains = skill.primitive("press").gains
    ctl = ImpedanceController(build_pinocchio(skill.tool), gains)
    inp = ControllerInput()
    inp.q[:] = READY_POSE
    inp.q_posture[:] = READY_POSE
    inp.dq[:] = 0.05
    return ctl, inp


def _numba_call(ctl: Any, inp: Any) -> Any:
    dyn = ctl.dynamics
    dyn.update(inp.q, inp.dq)
    numba_step(
        ctl._par,
        ctl._mem,
        dyn.M,
        dyn.bias,
        dyn.J,
        dyn.x,
        dyn.R,
        inp.q,
        inp.dq,
        inp.x_d,
        inp.R_d,
        inp.v_d,
        inp.a_d,
        inp.f_d,
        inp.f_ext,
        inp.q_posture,
        inp.feedforward,
        ctl._out,
    )
    return ctl.state.tau


def _fresh(code: str) -> float:
    """Seconds a fresh process takes for ``code`` (it prints them)."""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(p.stdout.strip().splitlines()[-1])


def _agreement(n: int = 200) -> float:
    """Largest relative difference of τ between the candidates over ``n`` random states."""
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(n):
        a, inp = _controller()
        b, _ = _controller()
        inp.q[:] += rng.uniform(-0.3, 0.3, 7)
        inp.dq[:] = rng.uniform(-1, 1, 7)
        a.dynamics.update(inp.q, inp.dq)
        inp.x_d[:] = a.dynamics.x + rng.uniform(-0.02, 0.02, 3)
        inp.f_d[:3] = rng.uniform(-10, 10, 3)
        inp.f_ext[:3] = inp.f_d[:3] * rng.uniform(0, 1.5)
        for _ in range(2):
            ta = a.step(inp).copy()
            tb = _numba_call(b, inp).copy()
        worst = max(worst, float(np.linalg.norm(ta - tb) / max(np.linalg.norm(ta), 1.0)))
    return worst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=5000)
    args = ap.parse_args()
    here = f"import sys; sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); import time; "
    t_import = _fresh(
        "import time; t = time.perf_counter(); import numba; print(time.perf_counter() - t)"
    )
    # the first call in a fresh process: a compile where the cache is cold, else a cache load
    first = (
        here + "t = time.perf_counter(); import law_candidates as c; "
        "ctl, inp = c._controller(); t1 = time.perf_counter(); c._numba_call(ctl, inp); "
        "print(time.perf_counter() - t1)"
    )
    cache = ROOT / "benchmarks" / "__pycache__"
    for f in cache.glob("law_candidates.*.nb*"):
        f.unlink()
    t_compile = _fresh(first)
    t_cached = _fresh(first)
    ctl, inp = _controller()
    ctl2, _ = _controller()
    _numba_call(ctl2, inp)
    cpp: list[float] = []
    nb: list[float] = []
    perf = time.perf_counter_ns
    gc.disable()
    for _ in range(args.repeats):
        s = perf()
        for _ in range(args.steps):
            ctl.step(inp)
        cpp.append((perf() - s) / args.steps / 1e3)
        s = perf()
        for _ in range(args.steps):
            _numba_call(ctl2, inp)
        nb.append((perf() - s) / args.steps / 1e3)
    gc.enable()
    s = perf()
    for _ in range(args.steps):
        ctl.dynamics.update(inp.q, inp.dq)
    model = (perf() - s) / args.steps / 1e3
    print(f"numba {numba.__version__}; medians of {args.repeats} × {args.steps} steps")
    print(f"the dynamics' update alone:      {model:7.2f} µs")
    print(f"control step, C++ (nanobind):    {statistics.median(cpp):7.2f} µs")
    print(f"control step, numba:             {statistics.median(nb):7.2f} µs")
    print(f"import numba (fresh process):    {t_import:7.3f} s")
    print(f"numba first call, cold cache:    {t_compile:7.3f} s (compile)")
    print(f"numba first call, warm cache:    {t_cached:7.3f} s (cache load)")
    print(f"largest relative |Δτ|, 200 random states: {_agreement():.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
