"""The compiled time-stepping kernel: the model's equations, written once.

Imports numpy and numba (through :mod:`frictionride._jit`) only; it checks nothing (the
callers validate) and works in SI units, every quantity a dynamic part measured from static
equilibrium, positive downward (docs/theory/index.md, "Conventions and units").

Oscillator, in centre-of-mass and relative coordinates (M = Mc + Mw, mu = Mc Mw / M):

    zg = (Mc zc + Mw zw)/M        M  zg'' = -dQ
    zr = zc - zw                  mu zr'' = -ko zr - co zr' + Ff + (Mc/M) dQ

The centre of mass never feels the friction, so only the relative coordinate sticks and
slips. In stick zr'' = 0 and the friction force that holds it is
``F_req = ko zr - (Mc/M) dQ`` (= -Fe - Mc dQ/M), which holds while |F_req| <= Fs. Joining
the bodies at zr' = 0 keeps zg' unchanged: it is the momentum-conserving join of
docs/theory/oscillator.md, "Switching rules".

Time step: velocity Verlet (second order) for zg and zr; the contact force at step n comes
from the contact equation (15) with the discrete convolution (13), implicit in dQ_n:

    dQ_n = kH (zw_n - H_n - r_n) / (1 + kH c_0),   w_n = c_0 dQ_n + H_n
    H_n  = Sum_{m>=1} c_m dQ_{n-m}

where c_m are the convolution weights of :mod:`frictionride.convolution` (by default exact
for the sqrt(t) start of g; or the paper's product trapezoid, c_0 = (dt/6) G[1],
c_m = (dt/6)(G[m-1] + 4 G[m] + G[m+1])).

Stick and slip switch inside the step: slip -> stick where the relative velocity crosses zero
(located on the step's quadratic velocity), stick -> slip where |F_req| reaches Fs (F_req is
linear over the step), and the rest of the step is integrated in the new state; the contact
force is then solved again with the corrected wheel position.

Friction laws (``vehicle.friction_law``) and contact laws (``contact.law``):

- constant (the paper's): Fs and Fk fixed.
- lenoir: the friction surface's normal force follows the suspension spring's load,
  N = N_static + kappa ko zr (>= 0), so Fs(zr) = Fs + ls zr, Fk(zr) = Fk + lk zr with
  ls = mu_s kappa ko, lk = mu_k kappa ko (:func:`_limits`). In stick zr stands still, so the
  limit is constant over a stick step and F_req still reaches it linearly; in slip the
  limits follow zr_n, which the position update gives before the forces are needed.
- stribeck: Fk(v) = Fk + (Fs - Fk) exp(-(|v|/v_s)^delta) (:func:`_kinetic`); the slip
  step's trapezoid is then implicit in v_rel and solved by Newton (:func:`_slip_velocity`).
- hertz: Q0 + dQ = C_H delta^(3/2) for a compression delta > 0, else 0 (free flight: the
  wheel falls, the beam vibrates on through its history); the contact equation is solved
  by Newton (:func:`_contact`), and each loss and re-contact is located inside its step.

A step is :func:`_predict`, the step as if nothing switched, taken for every lane under the
constant and Lenoir laws with linear contact (its laws' branches folded away, branch-free,
so that LLVM vectorises it across lanes), and, only for the lanes where it reports a switch
or that take the Stribeck law or Hertzian contact, :func:`_advance`: the same
:func:`_predict` under the lane's own laws, then the switch (:func:`_switch_point`,
:func:`_after_switch`, :func:`_split_trapezoid`). These functions are the only statement of
the eighth's equations in the package.
"""

from __future__ import annotations

import numpy as np

from ._jit import FASTMATH_MODE, kernel
from ._vector import (
    ROW_LANES,
    WIDTH as VECTOR_WIDTH,
    head_block4,
    head_run8,
    row_axpy,
    row_div,
    row_dot2,
    row_limit,
    row_madd,
    row_msub,
    row_mul,
    row_mul3,
    row_one_minus,
    row_select,
    row_sub2,
    row_switch_flag,
    row_trapezoid,
    row_verlet,
    tail_block4,
)

#: Rows of the kernel's output array, one per series.
SERIES = (
    "zc_m",
    "zw_m",
    "vc_ms",
    "vw_ms",
    "ac_ms2",
    "aw_ms2",
    "friction_n",
    "elastic_n",
    "dq_n",
    "w_m",
    "stick",
)
ZC, ZW, VC, VW, AC, AW, FF, FE, DQ, W, STICK = range(len(SERIES))
N_SERIES = len(SERIES)


@kernel
def _zero_crossing(v0, a0, a1, dt):
    """Time in [0, dt] where v(t) = v0 + a0 t + (a1 - a0) t^2 / (2 dt) vanishes (bisection)."""
    v_end = v0 + 0.5 * dt * (a0 + a1)
    if v0 * v_end > 0.0:
        # the damper's implicit velocity changed sign but the model did not: interpolate
        return dt
    lo = 0.0
    hi = dt
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        v = v0 + a0 * mid + (a1 - a0) * mid * mid / (2.0 * dt)
        if v * v0 > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


# The model's equations, each once (docs/theory/oscillator.md, "Equations of motion"); both kernels
# build their steps from these.


@kernel(inline=True)
def _verlet_position(z, v, a, dt):
    """Position (m) after a step of dt from position z, velocity v and acceleration a: the
    explicit half of velocity Verlet."""
    return z + dt * v + 0.5 * dt * dt * a


@kernel(inline=True)
def _trapezoid_velocity(v, a0, a1, dt):
    """Velocity (m/s) after a step of dt from v, the acceleration a0 -> a1 over it taken by
    the trapezoid: velocity Verlet's second half."""
    return v + 0.5 * dt * (a0 + a1)


@kernel(inline=True)
def _relative_acceleration(ko, zr, co, vr, sf, p, inv_mu):
    """zr'' of the suspension (m/s^2): mu zr'' = -ko zr - co vr - sf + p, with sf the
    friction's pull s F (N) and p = (Mc/M) dQ the contact force's share (N)."""
    return (-ko * zr - co * vr - sf + p) * inv_mu


@kernel(inline=True)
def _required_friction(ko, zr, p):
    """F_req = ko zr - (Mc/M) dQ (N): the friction force that holds the suspension still."""
    return ko * zr - p


@kernel(inline=True)
def _exceeds(force, limit):
    """Whether a stuck friction element's force passes its static limit: it slips."""
    return abs(force) > limit


@kernel(inline=True)
def _contact_excess(zg, cw, zr, hist, rn):
    """e = zw - H - r (m): the wheel's position less the rail's known deflection and the
    profile, from the centre of mass zg and the relative zr (zw = zg - (Mc/M) zr)."""
    return zg - cw * zr - hist - rn


@kernel(inline=True)
def _linear_contact(e, kh, inv_denom):
    """dQ of the linear contact, kH (e - c0 dQ), solved: kH e / (1 + kH c0) (N)."""
    return kh * e * inv_denom


@kernel(inline=True)
def _carbody_acceleration(ag, cc, ar):
    """The car body's acceleration zg'' + (Mw/M) zr'' (m/s^2)."""
    return ag + cc * ar


#: ``vehicle.friction_law`` codes (the vehicle array's ``law`` column).
CONSTANT, LENOIR, STRIBECK = 0.0, 1.0, 2.0
#: Most passes of the slip step's linearised Newton solve under the Stribeck law, and of the
#: Hertz contact's Newton solve; both stop as soon as an iterate repeats.
NEWTON_PASSES = 40


@kernel(inline=True)
def _limits(fs, fk, ls, lk, zr):
    """Static and kinetic friction limits (N) at relative displacement zr (m): Fs + ls zr and
    Fk + lk zr, never below 0 (the Lenoir link's normal force N_static + kappa ko zr >= 0;
    ls = lk = 0 for the other laws, and then the limits are Fs and Fk exactly)."""
    return max(0.0, fs + ls * zr), max(0.0, fk + lk * zr)


@kernel(inline=True)
def _kinetic(fs_z, fk_z, speed, law, vs, dex):
    """Kinetic friction force (N) at sliding speed ``speed`` = |v_rel| >= 0 (m/s) and its
    derivative in the speed (N s/m). Stribeck: Fk + (Fs - Fk) e, e = exp(-(speed/vs)^dex),
    written Fs e + Fk (1 - e) so that e = 1 and e = 0 give Fs and Fk exactly; other laws: Fk,
    0."""
    if law != STRIBECK:
        return fk_z, 0.0
    x = speed / vs
    xd = x**dex
    e = np.exp(-xd)
    force = fs_z * e + fk_z * (1.0 - e)
    if e == 0.0 or xd == 0.0:
        slope = 0.0
        if speed == 0.0 and dex == 1.0:
            slope = -(fs_z - fk_z) / vs
    else:
        slope = -(fs_z - fk_z) * e * dex * xd / speed
    return force, slope


@kernel(inline=True)
def _slip_velocity(
    v0, a0, h, zr_n, s, p1, ko, co, fs_z, fk_z, law, vs, dex, inv_mu, inv_damp, whole
):
    """The relative velocity after a slip of h seconds from (v0, a0), the damper and the
    friction taken trapezoidally: v = v0 + h/2 (a0 + (-ko zr_n - co v - s F(|v|) + p1)/mu).
    Returns (v, F(|v|)). With a friction force that does not depend on the speed this is one
    linear solve (``whole``: over a whole step, by ``inv_damp``; else from a switch, v0 = 0);
    under the Stribeck law it is solved by Newton on the friction linearised at the last
    iterate, started from v0. Returns (v, F(|v|), miss): ``miss`` 1.0 where Newton did not
    settle within NEWTON_PASSES passes (the caller refuses the run), else 0.0."""
    if law != STRIBECK:
        if whole:
            v = (
                v0
                + 0.5 * h * (a0 + _relative_acceleration(ko, zr_n, co, 0.0, s * fk_z, p1, inv_mu))
            ) * inv_damp
        else:
            v = (
                0.5
                * h
                * (a0 + _relative_acceleration(ko, zr_n, co, 0.0, s * fk_z, p1, inv_mu))
                / (1.0 + 0.5 * h * co * inv_mu)
            )
        return v, fk_z, 0.0
    v = v0
    miss = 1.0
    for _ in range(NEWTON_PASSES):
        force, slope = _kinetic(fs_z, fk_z, max(s * v, 0.0), law, vs, dex)
        # F(|v_n|) ~ F + slope (s v_n - s v): -s F(|v_n|) = -s (F - s slope v) - slope v_n
        v_new = (
            v0
            + 0.5
            * h
            * (
                a0
                + _relative_acceleration(ko, zr_n, co, 0.0, s * (force - s * slope * v), p1, inv_mu)
            )
        ) / (1.0 + 0.5 * h * (co + slope) * inv_mu)
        done = abs(v_new - v) <= 1e-15 * abs(v_new)
        v = v_new
        if done:
            miss = 0.0
            break
    force, _ = _kinetic(fs_z, fk_z, max(s * v, 0.0), law, vs, dex)
    return v, force, miss


@kernel(inline=True)
def _contact(e, kh, inv_denom, hertz, ch, d0, q0, c0):
    """Dynamic contact force dQ_n (N) from the contact equation, with e = zw_n - H_n - r_n
    (m): linear, dQ = kH (e - c0 dQ); Hertz, Q0 + dQ = C_H (d0 + d)^(3/2) for d0 + d > 0 and
    0 otherwise, d = e - c0 dQ the dynamic compression, solved by Newton on d (the residual
    is increasing and convex in d, so Newton from either side converges, from the right
    monotonically). Returns (dQ, d0 + d, miss): the force, the total compression (negative:
    the gap in free flight), and 1.0 where Newton did not settle within NEWTON_PASSES passes
    (the caller refuses the run), else 0.0."""
    if hertz == 0.0:
        return _linear_contact(e, kh, inv_denom), 0.0, 0.0
    free = e + c0 * q0  # the compression with no force at all
    if free + d0 <= 0.0:
        return -q0, d0 + free, 0.0
    d = e * inv_denom  # the linearised solution
    if d + d0 <= 0.0:
        d = free
    miss = 1.0
    for _ in range(NEWTON_PASSES):
        root = np.sqrt(d0 + d)
        residual = d - e + c0 * (ch * root * (d0 + d) - q0)
        d_new = d - residual / (1.0 + 1.5 * c0 * ch * root)
        if d_new + d0 <= 0.0:
            d_new = 0.5 * (d - d0)
        done = abs(d_new - d) <= 1e-15 * (d0 + abs(d))
        d = d_new
        if done:
            miss = 0.0
            break
    return ch * np.sqrt(d0 + d) * (d0 + d) - q0, d0 + d, miss


@kernel(inline=True)
def _predict(x, w, rn, dt, c0, general):
    """One step of lane ``w`` of the work array ``x`` as if it neither sticks nor slips anew.

    ``general`` False (a constant of the caller's code): the constant or the Lenoir friction
    law and linear contact, whatever the lane's laws; the laws' branches then fold away and
    the step is branch-free (stick and slip selected by s^2), so that a loop over the lanes
    vectorises. True: the lane's own laws, Stribeck's slip velocity and Hertz's contact
    solved by Newton (:func:`_slip_velocity`, :func:`_contact`), the slip velocity only in
    slip. Returns the state at step n, dQ_n and Ff_n; ``event``, 1.0 where the step
    switches (stick -> slip or slip -> stick) and must be taken again by :func:`_advance`;
    vr_s, ar_s, the slip prediction the switch starts from; the contact's total compression
    (:func:`_contact`); and whether the Newton solves of the slip velocity and of the
    contact missed (1.0) or settled."""
    zg, vg, ag, zr, vr, ar, s = x[ZG, w], x[VG, w], x[AG, w], x[ZR, w], x[VR, w], x[AR, w], x[SS, w]
    ko, co, fs, fk, kh, cw = x[KO, w], x[CO, w], x[FS, w], x[FK, w], x[KH, w], x[CW, w]
    inv_mu, inv_damp, friction, ls, lk = x[IMU, w], x[IDAMP, w], x[FRIC, w], x[LS, w], x[LK, w]
    law = x[LAWC, w] if general else CONSTANT
    hertz = x[HZ, w] if general else 0.0
    slip = s * s  # 1.0 in slip, 0.0 in stick
    zg_n = _verlet_position(zg, vg, ag, dt)
    zr_n = _verlet_position(zr, vr, ar, dt)  # vr = ar = 0 in stick
    q, gap, miss_c = _contact(
        _contact_excess(zg_n, cw, zr_n, x[HIST, w], rn),
        kh,
        x[IDEN, w],
        hertz,
        x[CH, w],
        x[D0, w],
        x[Q0, w],
        c0,
    )
    p1 = cw * q
    fs_z, fk_z = _limits(fs, fk, ls, lk, zr_n)  # Fs and Fk themselves but under Lenoir
    vr_s, f_kin, miss_v = 0.0, fk_z, 0.0
    if slip != 0.0 or not general:
        vr_s, f_kin, miss_v = _slip_velocity(
            vr,
            ar,
            dt,
            zr_n,
            s,
            p1,
            ko,
            co,
            fs_z,
            fk_z,
            law,
            x[VS, w],
            x[DEX, w],
            inv_mu,
            inv_damp,
            True,
        )
    ar_s = _relative_acceleration(ko, zr_n, co, vr_s, s * f_kin, p1, inv_mu)
    f_req = _required_friction(ko, zr_n, p1)
    ev_stick = np.float64(_exceeds(f_req, fs_z))
    ev_slip = friction * np.float64(s * vr_s <= 0.0)
    event = (1.0 - slip) * ev_stick + slip * ev_slip
    vr_n = slip * vr_s
    ar_n = slip * ar_s
    ff = (1.0 - slip) * f_req - s * f_kin
    ag_n = -q * x[IMT, w]
    vg_n = _trapezoid_velocity(vg, ag, ag_n, dt)
    return zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, q, ff, event, vr_s, ar_s, gap, miss_v, miss_c


@kernel(inline=True)
def _switch_point(x, w, ar_s, q, dt):
    """Where lane ``w``'s predicted step switches, and the state just after: stick -> slip
    where F_req (linear over the step) reaches +-Fs, slip -> stick where v_rel crosses zero
    (on the step's quadratic velocity; a slip again from rest where the joined bodies
    cannot hold). Returns (u, the switch's place in the step as a fraction; ar just before
    it; h, the rest of the step (s); ar just after it; zr at the step's end, as far as the
    switch decides it; s after the switch)."""
    zr, vr, ar, s = x[ZR, w], x[VR, w], x[AR, w], x[SS, w]
    ko, co, fs, fk, ls, lk = x[KO, w], x[CO, w], x[FS, w], x[FK, w], x[LS, w], x[LK, w]
    cw, inv_mu, law, vs, dex = x[CW, w], x[IMU, w], x[LAWC, w], x[VS, w], x[DEX, w]
    p0 = cw * x[QP, w]
    p1 = cw * q
    if s == 0.0:
        # the limit is the one at zr, which stands still in stick (so under Lenoir too)
        fs_z, fk_z = _limits(fs, fk, ls, lk, zr)
        f1 = _required_friction(ko, zr, p1)
        f0 = _required_friction(ko, zr, p0)
        s_new = -1.0 if f1 > 0.0 else 1.0
        lim = fs_z if f1 > 0.0 else -fs_z
        # already past the limit at the step's start (a release from zr0): slip from its start
        th = 0.0 if _exceeds(f0, fs_z) else ((lim - f0) / (f1 - f0) if f1 != f0 else 0.0)
        th = min(max(th, 0.0), 1.0)
        p_th = p0 + th * (p1 - p0)
        h = dt * (1.0 - th)
        f_start, _ = _kinetic(fs_z, fk_z, 0.0, law, vs, dex)
        a_start = _relative_acceleration(ko, zr, co, 0.0, s_new * f_start, p_th, inv_mu)
        u, ar_before, zr_n, s = th, 0.0, zr + 0.5 * a_start * h * h, s_new
    else:
        tau = _zero_crossing(vr, ar, ar_s, dt)
        u = tau / dt
        ar_before = ar + (ar_s - ar) * u
        zr_t = zr + vr * tau + 0.5 * ar * tau * tau + (ar_s - ar) * tau * tau * tau / (6.0 * dt)
        p_t = p0 + (tau / dt) * (p1 - p0)
        f_t = _required_friction(ko, zr_t, p_t)
        fs_z, fk_z = _limits(fs, fk, ls, lk, zr_t)
        h, a_start, zr_n, s = dt, 0.0, zr_t, 0.0
        if _exceeds(f_t, fs_z):
            s = -1.0 if f_t > 0.0 else 1.0
            h = dt - tau
            f_start, _ = _kinetic(fs_z, fk_z, 0.0, law, vs, dex)
            a_start = _relative_acceleration(ko, zr_t, co, 0.0, s * f_start, p_t, inv_mu)
            zr_n = zr_t + 0.5 * a_start * h * h
    return u, ar_before, h, a_start, zr_n, s


@kernel(inline=True)
def _after_switch(x, w, zr_n, q, s, h, a_start):
    """The relative motion at the end of a step that switched (:func:`_switch_point`), with
    the contact force q solved again for it: (vr_n, ar_n, Ff_n, s at the step's end, 1.0
    where the Newton solve of the slip velocity missed, else 0.0). A join that cannot hold
    to the step's end slips from rest; every slip restarts from v_rel = 0."""
    ko, co, fs, fk, ls, lk = x[KO, w], x[CO, w], x[FS, w], x[FK, w], x[LS, w], x[LK, w]
    inv_mu, inv_damp, law, vs, dex = x[IMU, w], x[IDAMP, w], x[LAWC, w], x[VS, w], x[DEX, w]
    p1 = x[CW, w] * q
    fs_z, fk_z = _limits(fs, fk, ls, lk, zr_n)
    vr_n, ar_n, miss = 0.0, 0.0, 0.0
    if s == 0.0:
        ff = _required_friction(ko, zr_n, p1)
        if _exceeds(ff, fs_z):
            # a join inside this step that cannot hold to its end: slip from rest
            s = -1.0 if ff > 0.0 else 1.0
            f_start, _ = _kinetic(fs_z, fk_z, 0.0, law, vs, dex)
            ar_n = _relative_acceleration(ko, zr_n, co, 0.0, s * f_start, p1, inv_mu)
            ff = -s * f_start
    else:
        vr_n, f_kin, miss = _slip_velocity(
            0.0, a_start, h, zr_n, s, p1, ko, co, fs_z, fk_z, law, vs, dex, inv_mu, inv_damp, False
        )
        if s * vr_n < 0.0:
            vr_n = 0.0
            f_kin, _ = _kinetic(fs_z, fk_z, 0.0, law, vs, dex)
        ar_n = _relative_acceleration(ko, zr_n, co, vr_n, s * f_kin, p1, inv_mu)
        ff = -s * f_kin
    return vr_n, ar_n, ff, s, miss


@kernel(inline=True)
def _split_trapezoid(ag, ag_n, cc, u, ar_in, ar_before, ar_after, ar_n):
    """What a step adds to the trapezoid sum of the car body's squared acceleration, in
    units of dt, with the trapezoid split at the switch u dt into the step, less the plain
    trapezoid over the step (m^2/s^4): the car body's acceleration ag + (Mw/M) ar jumps with
    ar there, and the split trapezoid stays second order across the jump."""
    ag_u = ag + u * (ag_n - ag)
    a_prev = _carbody_acceleration(ag, cc, ar_in)
    a_minus = _carbody_acceleration(ag_u, cc, ar_before)
    a_plus = _carbody_acceleration(ag_u, cc, ar_after)
    a_end = _carbody_acceleration(ag_n, cc, ar_n)
    return 0.5 * (
        u * (a_prev * a_prev + a_minus * a_minus)
        + (1.0 - u) * (a_plus * a_plus + a_end * a_end)
        - (a_prev * a_prev + a_end * a_end)
    )


@kernel(inline=True)
def _advance(x, w, rn, dt, c0):
    """One time step of lane ``w`` of the work array ``x``, switches included: the model's
    equations (module docstring).

    From ``x``: the state, centre of mass (zg, vg, ag), relative motion (zr, vr, ar) and s
    (0 stick, +-1 slip with the sign of v_rel) at step n-1, dQ_{n-1}; ``hist`` the part of
    the convolution known before step n (m); the constants of the vehicle: cw = Mc/M,
    inv_mtot = 1/M, inv_mu = M/(Mc Mw), inv_denom = 1/(1 + kH c0), inv_damp = 1/(1 + dt
    co / (2 mu)) (the damper taken trapezoidally over a whole step), friction 1.0 or 0.0;
    the laws (``general`` 1.0 under the Stribeck law or Hertzian contact): Lenoir slopes ls,
    lk of the friction limits (N/m, :func:`_limits`), ``law`` (:data:`CONSTANT`,
    :data:`LENOIR`, :data:`STRIBECK`), Stribeck velocity vs (m/s) and exponent dex,
    ``hertz`` 1.0 for Hertzian contact with C_H (N/m^1.5), static compression d0 (m) and
    static load q0 (N). ``rn`` the profile at step n (m), c0 the convolution's weight of
    dQ_n (m/N). Returns the state at step n, dQ_n, the friction force Ff_n, ``a2``
    (m^2/s^4, :func:`_split_trapezoid`; 0 where nothing switches), the contact's total
    compression (m; Hertz only, else 0), and whether a Newton solve of the slip velocity,
    or of the contact, missed in the step (1.0) or settled.
    """
    zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, q, ff, event, _, ar_s, gap, miss_v, miss_c = _predict(
        x, w, rn, dt, c0, x[GEN, w] != 0.0
    )
    if event == 0.0:
        return zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, x[SS, w], q, ff, 0.0, gap, miss_v, miss_c
    u, ar_before, h, a_start, zr_n, s = _switch_point(x, w, ar_s, q, dt)
    # the wheel moved within the step: solve the contact equation again
    cw = x[CW, w]
    e = _contact_excess(zg_n, cw, zr_n, x[HIST, w], rn)
    q, gap, miss = _contact(e, x[KH, w], x[IDEN, w], x[HZ, w], x[CH, w], x[D0, w], x[Q0, w], c0)
    miss_c = max(miss_c, miss)
    vr_n, ar_n, ff, s, miss = _after_switch(x, w, zr_n, q, s, h, a_start)
    miss_v = max(miss_v, miss)
    ag, ag_n = x[AG, w], -q * x[IMT, w]
    vg_n = _trapezoid_velocity(x[VG, w], ag, ag_n, dt)
    a2 = _split_trapezoid(ag, ag_n, 1.0 - cw, u, x[AR, w], ar_before, a_start, ar_n)
    return zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, s, q, ff, a2, gap, miss_v, miss_c


#: Columns of the vehicle array, one row per lane: masses (kg), suspension stiffness (N/m)
#: and damping (N s/m), friction limits at the static load (N), contact stiffness (N/m),
#: friction on (1.0) or off; the friction law (:data:`CONSTANT`, :data:`LENOIR`,
#: :data:`STRIBECK`), the Lenoir slopes of the static and kinetic limits (N/m), the Stribeck
#: velocity (m/s) and exponent, Hertzian contact (1.0) or linear, and the static load (N).
LANE_FIELDS = (
    "mc",
    "mw",
    "ko",
    "co",
    "fs",
    "fk",
    "kh",
    "friction",
    "law",
    "lenoir_fs",
    "lenoir_fk",
    "stribeck_v",
    "stribeck_exp",
    "hertz",
    "q0",
)
# fmt: off
(MC, MW, KO_, CO_, FS_, FK_, KH_, FRICTION, LAW, LENOIR_FS, LENOIR_FK, STRIBECK_V,
 STRIBECK_EXP, HERTZ, Q0_) = range(len(LANE_FIELDS))
# fmt: on
#: Lanes integrated together by one thread. Fixed, so that which lanes share a chunk never
#: depends on the number of threads (a lane's arithmetic does not depend on its chunk anyway).
LANE_WIDTH = 8
#: The vector loops run a chunk's lanes rounded up to a multiple of this (the padding lanes
#: repeat the first lane and are discarded); a runtime trip count, so that LLVM's loop
#: vectoriser, not its unroller, takes these loops.
LANE_GRAIN = 4
#: Exponential terms are padded with zero terms to a multiple of this, and the history sum
#: takes them, and the exact weights, in blocks of this many (written out for 8).
TERM_PAD = 8
#: Most exponential terms the kernel takes (the size of its terms' state array).
TERMS_CAP = 64
#: The history sums' form, fixed when :mod:`frictionride._jit` is imported. By default they
#: run across the lanes, each lane's in the order the code writes it. Under
#: ``FRICTIONRIDE_FASTMATH=reassoc`` they take the former form: per lane, vectorised over
#: the lane's history and re-associated, so that their last bits depend on the CPU's vector
#: width. That is faster for one lane, and slower for a sweep's many.
PER_LANE_SUMS = FASTMATH_MODE == "reassoc"

# Rows of a chunk's work array ``x[row, lane]``: one allocation with a constant row stride, so
# that LLVM proves the rows apart and vectorises the loops over lanes without alias checks.
# State at step n-1, constants, the step's inputs, the predicted step n, its switch flag.
# fmt: off
(ZG, VG, AG, ZR, VR, AR, SS,
 KO, CO, FS, FK, KH, CW, CC, IMT, IMU, IDEN, IDAMP, FRIC,
 LS, LK, LAWC, VS, DEX, HZ, CH, D0, Q0, GEN,
 HIST, QP, GAP,
 NZG, NVG, NAG, NZR, NVR, NAR, NQ, NFF, EV) = range(41)
# fmt: on
N_ROWS = 63  # with the section's running sums (A_*, below)


@kernel(inline=True)
def _put_step(x, w, zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, q, ff):
    """Lane ``w``'s step n into the work array's predicted rows."""
    x[NZG, w] = zg_n
    x[NVG, w] = vg_n
    x[NAG, w] = ag_n
    x[NZR, w] = zr_n
    x[NVR, w] = vr_n
    x[NAR, w] = ar_n
    x[NQ, w] = q
    x[NFF, w] = ff


@kernel(inline=True)
def _term(terms, coef, k, w, entry):
    """Exponential term k of lane w one step on, T_k(n) = z_k T_k(n-1) + dQ_{n-H-1}; returns
    (Re, Im) T_k(n)."""
    a = terms[0, k, w]
    b = terms[1, k, w]
    t_re = (coef[0, k] * a + entry) - coef[1, k] * b
    t_im = coef[0, k] * b + coef[1, k] * a
    terms[0, k, w] = t_re
    terms[1, k, w] = t_im
    return t_re, t_im


@kernel(inline=True)
def _two_terms(terms, coef, k, w, entry):
    """Terms k and k + 1 of lane w one step on; returns their share of H_n,
    Re(a_k T_k(n)) + Re(a_k+1 T_k+1(n)) (m), summed left to right."""
    p_re, p_im = _term(terms, coef, k, w, entry)
    q_re, q_im = _term(terms, coef, k + 1, w, entry)
    return ((coef[2, k] * p_re - coef[3, k] * p_im) + coef[2, k + 1] * q_re) - coef[3, k + 1] * q_im


@kernel(inline=True)
def _history_across_lanes(x, ring, terms, coef, head, n_terms, n_w, slot, start):
    """H_n of every lane into x[HIST], always in this order: the terms eight at a time, then
    the head eight at a time from the oldest weight, so that dQ_{n-1}, the one value the sum
    waits for, comes last. Every loop runs across the lanes."""
    n_head = head.shape[0]
    n_head_blocks = n_head // TERM_PAD
    window = ring[start : start + n_head]
    for w in range(n_w):
        x[HIST, w] = 0.0
    for kb in range(n_terms // TERM_PAD):
        k = kb * TERM_PAD
        for w in range(n_w):
            entry = ring[slot, w]
            x[HIST, w] += (
                _two_terms(terms, coef, k, w, entry) + _two_terms(terms, coef, k + 2, w, entry)
            ) + (
                _two_terms(terms, coef, k + 4, w, entry) + _two_terms(terms, coef, k + 6, w, entry)
            )
    for ib in range(n_head_blocks):
        i = ib * TERM_PAD
        for w in range(n_w):
            x[HIST, w] += (
                (
                    (head[i] * window[i, w] + head[i + 1] * window[i + 1, w])
                    + head[i + 2] * window[i + 2, w]
                )
                + head[i + 3] * window[i + 3, w]
            ) + (
                (
                    (head[i + 4] * window[i + 4, w] + head[i + 5] * window[i + 5, w])
                    + head[i + 6] * window[i + 6, w]
                )
                + head[i + 7] * window[i + 7, w]
            )
    for i in range(n_head_blocks * TERM_PAD, n_head):
        for w in range(n_w):
            x[HIST, w] += head[i] * window[i, w]


@kernel(inline=True)
def _history_per_lane(x, ring, tail, head, n_terms, n_lanes, slot, start):
    """H_n of every lane into x[HIST], the former way (:data:`PER_LANE_SUMS`): per lane, a
    dot product over its ring row's window, then the terms, T_k(n) = z_k T_k(n-1) +
    dQ_{n-H-1}; both loops vectorise over the history only by re-association."""
    n_head = head.shape[0]
    # the window as a view, so that its indices count from 0: LLVM then knows them
    # non-negative and loads the window as vectors, not element by element
    window = ring[:, start : start + n_head]
    for w in range(n_lanes):
        h = 0.0
        for i in range(n_head):
            h += head[i] * window[w, i]
        if n_terms > 0:
            entry = ring[w, slot]
            for k in range(n_terms):
                a = tail[w, 0, k]
                b = tail[w, 1, k]
                t_re = tail[w, 2, k] * a - tail[w, 3, k] * b + entry
                t_im = tail[w, 2, k] * b + tail[w, 3, k] * a
                tail[w, 0, k] = t_re
                tail[w, 1, k] = t_im
                h += tail[w, 4, k] * t_re - tail[w, 5, k] * t_im
        x[HIST, w] = h


@kernel(inline=True)
def count_loss(lost, w, gap0, gap1):
    """Lane w's loss of contact over one step from the total compression at its ends (m):
    lost[w] += (time without contact, in steps, the crossing located by linear
    interpolation; 1 where contact is lost; 1 where the step ends without contact)."""
    if gap1 <= 0.0:
        lost[w, 2] += 1.0
        if gap0 > 0.0:
            lost[w, 1] += 1.0
            lost[w, 0] += gap1 / (gap1 - gap0)
        else:
            lost[w, 0] += 1.0
    elif gap0 <= 0.0:
        lost[w, 0] += gap0 / (gap0 - gap1)


@kernel(inline=True)
def union_loss(union, row, g, j0, j1, first, n_c):
    """A vehicle's loss of contact, any wheel's, at sample j1 of its wheels' gaps g[i, j1]
    (> 0 in contact, linear between samples; m or N), into union[row]: (the time, in steps,
    during which any wheel is out of contact, the number of such intervals, the samples with
    some wheel out); the time and intervals over the step from sample j0 unless ``first``.
    Within a step a wheel's gap changes sign at most once, so each wheel is out over a
    step's start, its end, all of it or none of it, and the wheels are out together over the
    longest start and the longest end, or all of the step (n_c wheels)."""
    for i in range(n_c):
        if g[i, j1] <= 0.0:
            union[row, 2] += 1.0
            break
    if first:
        return
    whole = False
    out0 = False
    out1 = False
    start = 0.0
    end = 0.0
    for i in range(n_c):
        g0 = g[i, j0]
        g1 = g[i, j1]
        out0 |= g0 <= 0.0
        out1 |= g1 <= 0.0
        if g0 <= 0.0 and g1 <= 0.0:
            whole = True
        elif g0 <= 0.0:
            start = max(start, g0 / (g0 - g1))
        elif g1 <= 0.0:
            end = max(end, g1 / (g1 - g0))
    union[row, 0] += 1.0 if whole else min(1.0, start + end)
    # an interval begins in the step: after a sample where no wheel is out, or after one
    # wheel's contact returns before another's is lost
    if out1 and (not out0 or (not whole and start + end < 1.0)):
        union[row, 1] += 1.0


#: What the kernel sums over a run's evaluated section (the samples from n_lead to the
#: end), per lane, into ``stats_out[lane]`` (SI; counts as floats): the sum of the car body
#: acceleration and of its square, each in the partial-sum order of
#: :func:`frictionride.metrics._section_stats` (four partials, sample j into partial j % 4,
#: the last n % 4 samples added after), so that a streamed run's sums have the bits of the
#: same run's stored series; the samples that stick, the stick -> slip transitions, the
#: samples with Q0 + dQ <= 0 and, Q0 + dQ linear between samples, the time (in steps) it
#: spends <= 0 and the times it falls to 0; the first and last acceleration, the
#: acceleration's and dQ's extremes (which skip NaN: a NaN sample makes sum_sq NaN).
STATS_FIELDS = (
    "sum_ac",
    "sum_sq",
    "stick_steps",
    "slip_events",
    "loss_steps",
    "loss_time_steps",
    "loss_events",
    "ac_first",
    "ac_last",
    "ac_max",
    "ac_min",
    "dq_min",
    "dq_max",
)
# fmt: off
(S_SUM, S_SQ, S_STICK, S_SLIP, S_LOSS, S_LOSS_T, S_LOSS_EV, S_FIRST, S_LAST, S_AMAX, S_AMIN,
 S_DMIN, S_DMAX) = range(len(STATS_FIELDS))
# fmt: on
N_STATS = len(STATS_FIELDS)
# rows of a chunk's running sums, in the work array after the step's rows (one allocation,
# as the work array's comment says): the four partials of each sum, up to three last
# samples taken after them, the counts (the stick -> slip transitions counted where a lane
# switches), the extremes, the current sample's car body acceleration, and Q0 + dQ of the
# current and the previous sample (in turn)
# fmt: off
(A_T0, A_T1, A_T2, A_T3, A_S0, A_S1, A_S2, A_S3, A_R0, A_R1, A_R2, A_STICK, A_SLIP, A_LOSS,
 A_FIRST, A_AMAX, A_AMIN, A_DMIN, A_DMAX, A_AC, A_Q, A_Q1) = range(41, 63)
# fmt: on


#: Columns of a run's counts, per lane (every layout): the steps whose friction solve did not
#: settle within NEWTON_PASSES passes (the eighth's Newton solve of a Stribeck slip velocity;
#: a vehicle's stick and slip states and friction forces), and the steps whose contact
#: solve did not converge (a Hertzian contact's Newton solve; a vehicle's coupled contact
#: equations); after them, the first such step of each (0: none). A run with any is refused
#: (:func:`frictionride.simulation.refuse_unsettled`).
COUNT_FIELDS = ("unsettled_steps", "unconverged_contact_steps")
N_COUNTS = 2 * len(COUNT_FIELDS)


@kernel(inline=True)
def _count_unsettled(counts_out, lane, field, step):
    """Count a step of lane ``lane`` whose solve ``field`` (:data:`COUNT_FIELDS`) did not
    settle, and keep the first such step after the counts."""
    counts_out[lane, field] += 1.0
    first = len(COUNT_FIELDS) + field
    if counts_out[lane, first] == 0.0:
        counts_out[lane, first] = step


@kernel(inline=True)
def _section_step(acc, lin, x, n_w, j, n_full):
    """Sample j of the section (j >= 0) into every lane's running sums, from the work
    array's step (the car body acceleration, the stick flag, dQ over the static load), one
    loop across the lanes: ``n_full`` samples go into the four partials, the rest (at most
    three) are kept to be added after them. Branch-free (so that it vectorises), but for
    the loss of contact's interpolation, taken lane by lane only at the steps where some
    lane's Q0 + dQ is <= 0 at either end. The extremes ignore NaN: a NaN sample makes the
    sum of squares NaN, which the metrics read as a run that is not finite."""
    first = j == 0
    if first:
        for w in range(n_w):
            a = _carbody_acceleration(x[AG, w], x[CC, w], x[AR, w])
            acc[A_FIRST, w] = a
            acc[A_AMAX, w] = a
            acc[A_AMIN, w] = a
            acc[A_DMIN, w] = x[NQ, w]
            acc[A_DMAX, w] = x[NQ, w]
    if j >= n_full:
        for w in range(n_w):
            acc[A_R0 + j - n_full, w] = _carbody_acceleration(x[AG, w], x[CC, w], x[AR, w])
    # a sample in the partials adds a and a^2 to partial j % 4; one of the last n % 4 adds
    # 0 * a (bit for bit nothing) there instead
    full = 1.0 if j < n_full else 0.0
    p = j & 3 if j < n_full else 0
    cur = A_Q + (j & 1)  # Q0 + dQ of this sample and the one before, in turn
    prev = A_Q + 1 - (j & 1)
    edge = 0.0
    for w in range(n_w):
        a = _carbody_acceleration(x[AG, w], x[CC, w], x[AR, w])
        d = x[NQ, w]
        q = x[Q0, w] + d
        lost = 1.0 if q <= 0.0 else 0.0
        acc[A_AC, w] = a
        acc[A_T0 + p, w] += full * a
        acc[A_S0 + p, w] += full * (a * a)
        acc[A_STICK, w] += 1.0 if x[SS, w] == 0.0 else 0.0
        acc[A_LOSS, w] += lost
        acc[A_AMAX, w] = max(a, acc[A_AMAX, w])
        acc[A_AMIN, w] = min(a, acc[A_AMIN, w])
        acc[A_DMAX, w] = max(d, acc[A_DMAX, w])
        acc[A_DMIN, w] = min(d, acc[A_DMIN, w])
        # this sample or the one before without contact
        edge += lost + (1.0 if acc[prev, w] <= 0.0 else 0.0)
        acc[cur, w] = q
    if edge > 0.0 and not first:
        for w in range(n_w):
            count_loss(lin, w, acc[prev, w], acc[cur, w])


@kernel(inline=True)
def _section_stats_out(acc, lin, n_rest, stats_out, n_lanes):
    """The running sums into stats_out (:data:`STATS_FIELDS`)."""
    for w in range(n_lanes):
        total = (acc[A_T0, w] + acc[A_T1, w]) + (acc[A_T2, w] + acc[A_T3, w])
        sum_sq = (acc[A_S0, w] + acc[A_S1, w]) + (acc[A_S2, w] + acc[A_S3, w])
        for i in range(n_rest):
            total += acc[A_R0 + i, w]
            sum_sq += acc[A_R0 + i, w] * acc[A_R0 + i, w]
        stats_out[w, S_SUM] = total
        stats_out[w, S_SQ] = sum_sq
        stats_out[w, S_STICK] = acc[A_STICK, w]
        stats_out[w, S_SLIP] = acc[A_SLIP, w]
        stats_out[w, S_LOSS] = acc[A_LOSS, w]
        stats_out[w, S_LOSS_T] = lin[w, 0]
        stats_out[w, S_LOSS_EV] = lin[w, 1]
        stats_out[w, S_FIRST] = acc[A_FIRST, w]
        stats_out[w, S_LAST] = acc[AG, w] + acc[CC, w] * acc[AR, w]  # the run's last step
        stats_out[w, S_AMAX] = acc[A_AMAX, w]
        stats_out[w, S_AMIN] = acc[A_AMIN, w]
        stats_out[w, S_DMIN] = acc[A_DMIN, w]
        stats_out[w, S_DMAX] = acc[A_DMAX, w]


@kernel(inline=True)
def _filter_sample(pend, acc, src, fir, dec_out, phase, k_hi, row_hi, down, n_dec, n_w, n_lanes):
    """One sample of every lane's car body acceleration (row ``src`` of ``acc``) into the anti-alias
    filter's outputs it reaches: for sample i, output k takes fir[i - k down + half] a_i
    into pend[k % rows], from k_hi = floor((i + half)/down) (tap ``phase`` = (i + half) %
    down, row ``row_hi``) down while the tap stays in the filter; the output that takes the
    filter's last tap is complete and goes to dec_out[lane, k], its row cleared for output
    k + rows. Each output thus sums Sum_m fir[m] a[k down - half + m] in the order of m,
    across the lanes; no integer division (a step of the kernel takes a few dozen cycles)."""
    n_pend = pend.shape[0]
    last = fir.shape[0] - 1
    tap = phase
    k = k_hi
    row = row_hi
    while tap <= last and k >= 0:
        if k < n_dec:
            c = fir[tap]
            for w in range(n_w):
                pend[row, w] += c * acc[src, w]
            if tap == last:
                for w in range(n_lanes):
                    dec_out[w, k] = pend[row, w]
                for w in range(n_w):
                    pend[row, w] = 0.0
        tap += down
        k -= 1
        row = row - 1 if row > 0 else n_pend - 1


@kernel(inline=True)
def _filter_next(phase, k_hi, row_hi, down, n_pend):
    """The next sample's place in the filter (:func:`_filter_sample`): (i + half) one on,
    k_hi down + phase, and k_hi's row among the n_pend outputs under way."""
    phase += 1
    if phase == down:
        return 0, k_hi + 1, row_hi + 1 if row_hi + 1 < n_pend else 0
    return phase, k_hi, row_hi


@kernel(inline=True)
def _filter_tail(pend, acc, src, fir, dec_out, phase, k_hi, row_hi, down, n_dec, n_w, n_lanes, n):
    """The filter's last outputs (:func:`_filter_sample`), after the run's last sample n:
    the samples after the run taken as zeros (row ``src`` of ``acc`` cleared)."""
    for w in range(n_w):
        acc[src, w] = 0.0
    half = fir.shape[0] // 2
    while n_dec > 0 and n < (n_dec - 1) * down + half:
        n += 1
        phase, k_hi, row_hi = _filter_next(phase, k_hi, row_hi, down, pend.shape[0])
        _filter_sample(pend, acc, src, fir, dec_out, phase, k_hi, row_hi, down, n_dec, n_w, n_lanes)


@kernel(inline=True)
def _chunk_lanes(vehicle, r0, v0, zr0, dt, c0):
    """A chunk's work array (:data:`N_ROWS` x LANE_WIDTH): each lane's constants from its
    row of ``vehicle`` (:data:`LANE_FIELDS`; the padding lanes repeat the first) and its
    state at the start of the run."""
    n_lanes = vehicle.shape[0]
    x = np.zeros((N_ROWS, LANE_WIDTH))
    for w in range(LANE_WIDTH):
        src = w if w < n_lanes else 0
        mc = vehicle[src, MC]
        mw = vehicle[src, MW]
        fr = vehicle[src, FRICTION] != 0.0
        x[KO, w] = vehicle[src, KO_]
        x[CO, w] = vehicle[src, CO_]
        x[FS, w] = vehicle[src, FS_] if fr else 0.0
        x[FK, w] = vehicle[src, FK_] if fr else 0.0
        x[KH, w] = vehicle[src, KH_]
        x[FRIC, w] = 1.0 if fr else 0.0
        law = vehicle[src, LAW] if fr else CONSTANT
        x[LAWC, w] = law
        x[LS, w] = vehicle[src, LENOIR_FS] if (fr and law == LENOIR) else 0.0
        x[LK, w] = vehicle[src, LENOIR_FK] if (fr and law == LENOIR) else 0.0
        x[VS, w] = vehicle[src, STRIBECK_V]
        x[DEX, w] = vehicle[src, STRIBECK_EXP]
        x[HZ, w] = 1.0 if vehicle[src, HERTZ] != 0.0 else 0.0
        x[Q0, w] = vehicle[src, Q0_]
        # Hertz: Q = C_H delta^(3/2) with the stiffness 3/2 Q0/d0 at the static load equal to
        # kH, so d0 = 3/2 Q0/kH and C_H = Q0/d0^(3/2)
        x[D0, w] = 1.5 * x[Q0, w] / x[KH, w]
        x[CH, w] = x[Q0, w] / (x[D0, w] * np.sqrt(x[D0, w]))
        x[GEN, w] = 1.0 if (law == STRIBECK or x[HZ, w] != 0.0) else 0.0
        x[GAP, w] = x[D0, w]
        m_tot = mc + mw
        x[CW, w] = mc / m_tot
        x[CC, w] = mw / m_tot
        x[IMT, w] = 1.0 / m_tot
        x[IMU, w] = m_tot / (mc * mw)
        x[IDEN, w] = 1.0 / (1.0 + x[KH, w] * c0)
        x[IDAMP, w] = 1.0 / (1.0 + 0.5 * dt * x[CO, w] * x[IMU, w])
        # start in equilibrium on the profile ("Start of a run" in docs/theory/irregularity.md),
        # or with the car body released at zr0 above the wheel, the wheel on the profile unloaded
        x[ZG, w] = r0 + x[CW, w] * zr0
        x[VG, w] = v0
        x[ZR, w] = zr0
        fs_start, _ = _limits(x[FS, w], x[FK, w], x[LS, w], x[LK, w], zr0)
        x[SS, w] = 0.0 if (fr and fs_start > 0.0) else 1.0
    return x


@kernel(inline=True)
def _chunk_history(poles, residues, n_lanes, n_head):
    """A chunk's convolution state: (ring, terms, coef, tail, n_terms).

    Head: dQ_{n-R}..dQ_{n-1} kept twice over in a ring (slot j % R and j % R + R hold dQ_j,
    R = H + 1), so that the head's window is H consecutive slots; the slot about to take
    dQ_n holds dQ_{n-H-1}, the tail's entry. Tail: each term's state T_k per lane, beside the
    poles z_k and residues a_k; padded with zero terms to a multiple of TERM_PAD. By default
    the lanes sit side by side (columns, as in the work array): the ring has a row per slot,
    the terms' states a column per lane, and the poles and residues are one row for all
    lanes; the padding lanes' ring stays zero, and so does their history. The per-lane form
    (PER_LANE_SUMS) keeps a ring row per lane and each lane's terms' states (rows 0, 1)
    beside copies of the coefficients (rows 2-5), a constant stride apart so that its loop
    over terms needs no alias checks."""
    n_ring = n_head + 1
    n_poles = poles.shape[0]
    n_terms = ((n_poles + TERM_PAD - 1) // TERM_PAD) * TERM_PAD
    if PER_LANE_SUMS:
        ring = np.zeros((n_lanes, 2 * n_ring))
    else:
        ring = np.zeros((2 * n_ring, LANE_WIDTH))
    terms = np.zeros((0 if PER_LANE_SUMS else 2, TERMS_CAP, LANE_WIDTH))
    coef = np.zeros((4, TERMS_CAP))
    tail = np.zeros((n_lanes if PER_LANE_SUMS else 0, 6, TERMS_CAP))
    for k in range(n_poles):
        coef[0, k] = poles[k].real
        coef[1, k] = poles[k].imag
        coef[2, k] = residues[k].real
        coef[3, k] = residues[k].imag
    for w in range(tail.shape[0]):
        for k in range(n_poles):
            for row in range(4):
                tail[w, 2 + row, k] = coef[row, k]
    return ring, terms, coef, tail, n_terms


@kernel(inline=True)
def _record_start(series, x, r0, v0, zr0):
    """Lane 0's start, at rest, into every series (:data:`SERIES`)."""
    for i in range(N_SERIES):
        series[i, 0] = 0.0
    series[ZC, 0] = r0 + zr0
    series[ZW, 0] = r0
    series[VC, 0] = v0
    series[VW, 0] = v0
    series[STICK, 0] = 1.0 if x[SS, 0] == 0.0 else 0.0


@kernel(inline=True)
def _record(series, x, n, c0):
    """Lane 0's step n into every series (:data:`SERIES`)."""
    zg_n = x[ZG, 0]
    zr_n = x[ZR, 0]
    vr_n = x[VR, 0]
    series[ZC, n] = zg_n + x[CC, 0] * zr_n
    series[ZW, n] = zg_n - x[CW, 0] * zr_n
    series[VC, n] = x[VG, 0] + x[CC, 0] * vr_n
    series[VW, n] = x[VG, 0] - x[CW, 0] * vr_n
    series[AC, n] = _carbody_acceleration(x[AG, 0], x[CC, 0], x[AR, 0])
    series[AW, n] = x[AG, 0] - x[CW, 0] * x[AR, 0]
    series[FF, n] = x[NFF, 0]
    series[FE, n] = -x[KO, 0] * zr_n - x[CO, 0] * vr_n
    series[DQ, n] = x[NQ, 0]
    series[W, n] = c0 * x[NQ, 0] + x[HIST, 0]
    series[STICK, n] = 1.0 if x[SS, 0] == 0.0 else 0.0


@kernel(inline=True)
def _chunk_start(x, lin, series, record, r0, v0, zr0, first, n_lead, n_w, n_full, outs):
    """A chunk's sample 0, at rest (a = 0 and dQ = 0: the work array's step rows are still
    zero), into the outputs ``outs`` (ac_out, stick_out, dq_out) where they hold it
    (``first`` 0), lane 0's series where they are recorded (``record``), and the section's
    sums (the work array's A_* rows, and ``lin``) where it starts there (``n_lead`` 0)."""
    ac_out, stick_out, dq_out = outs
    n_lanes = ac_out.shape[0]
    if first == 0:
        for w in range(n_lanes):
            ac_out[w, 0] = 0.0
            stick_out[w, 0] = 1 if x[SS, w] == 0.0 else 0
            dq_out[w, 0] = 0.0
    if record:
        _record_start(series, x, r0, v0, zr0)
    if n_lead == 0:
        _section_step(x, lin, x, n_w, 0, n_full)


@kernel(inline=True)
def _chunk_sums(n_steps, n_lead, n_lanes, fir, down):
    """A chunk's section, and its sums' arrays beside the work array's A_* rows: the switch
    corrections, the losses of contact (:func:`_chunk_switches`, :func:`count_loss`), the
    loss counted from the sums, and the anti-alias filter's outputs under way (a row for each
    output the current sample can reach, and one to spare; nothing reaches them from before
    the run: the filter's zero padding) and its place (:func:`_filter_start`)."""
    n_section = n_steps + 1 - n_lead
    n_pend, phase, k_hi, row_hi = _filter_start(fir.shape[0] // 2, down)
    a2_sum = np.zeros(n_lanes)
    lost = np.zeros((n_lanes, 3))
    lin = np.zeros((LANE_WIDTH, 3))
    pend = np.zeros((n_pend, LANE_WIDTH))
    return n_section, (n_section // 4) * 4, a2_sum, lost, lin, pend, n_pend, phase, k_hi, row_hi


@kernel(inline=True)
def _chunk_end(x, lin, n_section, n_full, a2_sum, lost, stats_out, a2_out, loss_out):
    """The chunk's totals into its outputs: the section's running sums
    (:func:`_section_stats_out`), the switch corrections and the losses of contact."""
    n_lanes = stats_out.shape[0]
    _section_stats_out(x, lin, n_section - n_full, stats_out, n_lanes)
    for w in range(n_lanes):
        a2_out[w] = a2_sum[w]
        for j in range(3):
            loss_out[w, j] = lost[w, j]


@kernel(nrt=False)
def _chunk_switches(x, n_lanes, rn, dt, c0, n, n_lead, a2_sum, lost, counts_out):
    """Step n again for the lanes whose prediction switches (or that take the scalar step
    every time): :func:`_advance`, its unsettled solves counted, its switch and its split
    trapezoid, its loss of contact counted where the section holds step n."""
    for w in range(n_lanes):
        if x[EV, w] != 0.0:
            zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, s_n, q, ff, a2, gap, miss_v, miss_c = _advance(
                x, w, rn, dt, c0
            )
            if miss_v != 0.0:
                _count_unsettled(counts_out, w, 0, n)
            if miss_c != 0.0:
                _count_unsettled(counts_out, w, 1, n)
            _put_step(x, w, zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, q, ff)
            if n > n_lead:
                # a stick -> slip transition between two samples of the section
                if x[SS, w] == 0.0 and s_n != 0.0:
                    x[A_SLIP, w] += 1.0  # the running sums' row
                a2_sum[w] += a2
                if x[HZ, w] != 0.0:
                    count_loss(lost, w, x[GAP, w], gap)
            x[SS, w] = s_n
            x[GAP, w] = gap


@kernel(inline=True)
def _chunk_commit(x, ring, n_w, n_lanes, n_ring, slot):
    """Step n becomes the state, and its dQ enters the history's ring (both its slots)."""
    for w in range(n_w):
        x[ZG, w] = x[NZG, w]
        x[VG, w] = x[NVG, w]
        x[AG, w] = x[NAG, w]
        x[ZR, w] = x[NZR, w]
        x[VR, w] = x[NVR, w]
        x[AR, w] = x[NAR, w]
    for w in range(n_lanes):
        if PER_LANE_SUMS:
            ring[w, slot] = x[NQ, w]
            ring[w, slot + n_ring] = x[NQ, w]
        else:
            ring[slot, w] = x[NQ, w]
            ring[slot + n_ring, w] = x[NQ, w]


@kernel(inline=True)
def _chunk_outputs(x, acc, lin, n, first, n_lead, n_w, n_lanes, n_full, ac_out, stick_out, dq_out):
    """Step n into the outputs where they hold it, and into the section's sums where the
    section holds it (else only its car body acceleration, for the filter)."""
    if n >= first:
        i = n - first
        for w in range(n_lanes):
            ac_out[w, i] = _carbody_acceleration(x[AG, w], x[CC, w], x[AR, w])
            stick_out[w, i] = 1 if x[SS, w] == 0.0 else 0
            dq_out[w, i] = x[NQ, w]
    if n >= n_lead:
        _section_step(acc, lin, x, n_w, n - n_lead, n_full)
    else:
        for w in range(n_w):
            acc[A_AC, w] = _carbody_acceleration(x[AG, w], x[CC, w], x[AR, w])


@kernel
def _run_chunk(
    head,
    c0,
    poles,
    residues,
    r,
    v0,
    zr0,
    vehicle,
    dt,
    n_lead,
    ac_out,
    stick_out,
    dq_out,
    a2_out,
    loss_out,
    series,
    fir,
    down,
    dec_out,
    stats_out,
    counts_out,
):
    """Up to LANE_WIDTH lanes over the whole run (arguments as for :func:`run_lanes`)."""
    n_lanes = vehicle.shape[0]
    n_w = ((n_lanes + LANE_GRAIN - 1) // LANE_GRAIN) * LANE_GRAIN
    n_steps = r.shape[0] - 1
    n_head = head.shape[0]
    record = series.shape[1] > 0

    x = _chunk_lanes(vehicle, r[0], v0, zr0, dt, c0)
    ring, terms, coef, tail, n_terms = _chunk_history(poles, residues, n_lanes, n_head)
    n_ring = n_head + 1
    first = n_steps + 1 - ac_out.shape[1]  # the first step the outputs hold
    sums = _chunk_sums(n_steps, n_lead, n_lanes, fir, down)
    n_section, n_full, a2_sum, lost, lin, pend, n_pend, phase, k_hi, row_hi = sums
    acc = x  # the section's running sums (STATS_FIELDS): the work array's rows A_*
    n_dec = dec_out.shape[1]
    outs = (ac_out, stick_out, dq_out)
    _chunk_start(x, lin, series, record, r[0], v0, zr0, first, n_lead, n_w, n_full, outs)
    if n_dec > 0:
        _filter_sample(
            pend, acc, A_AC, fir, dec_out, phase, k_hi, row_hi, down, n_dec, n_w, n_lanes
        )
    slot = 0  # n % n_ring
    for n in range(1, n_steps + 1):
        slot = slot + 1 if slot + 1 < n_ring else 0
        start = slot + 1 if slot + 1 < n_ring else 0  # (n - H) % R
        if PER_LANE_SUMS:
            _history_per_lane(x, ring, tail, head, n_terms, n_lanes, slot, start)
        else:
            _history_across_lanes(x, ring, terms, coef, head, n_terms, n_w, slot, start)

        # every lane's step as if nothing switched, vectorised; then the switching lanes
        rn = r[n]
        for w in range(n_w):
            x[QP, w] = x[NQ, w]
            zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, q, ff, event, _, _, _, _, _ = _predict(
                x, w, rn, dt, c0, False
            )
            _put_step(x, w, zg_n, vg_n, ag_n, zr_n, vr_n, ar_n, q, ff)
            x[EV, w] = event + x[GEN, w]  # the other laws take the scalar step every time
        events = 0.0
        for w in range(n_lanes):  # padding lanes are never corrected: nobody reads them
            events += x[EV, w]
        if events > 0.0:
            _chunk_switches(x, n_lanes, rn, dt, c0, n, n_lead, a2_sum, lost, counts_out)
        _chunk_commit(x, ring, n_w, n_lanes, n_ring, slot)
        _chunk_outputs(
            x, acc, lin, n, first, n_lead, n_w, n_lanes, n_full, ac_out, stick_out, dq_out
        )
        if n_dec > 0:
            phase, k_hi, row_hi = _filter_next(phase, k_hi, row_hi, down, n_pend)
            _filter_sample(
                pend, acc, A_AC, fir, dec_out, phase, k_hi, row_hi, down, n_dec, n_w, n_lanes
            )
        if record:
            _record(series, x, n, c0)
    _filter_tail(
        pend, acc, A_AC, fir, dec_out, phase, k_hi, row_hi, down, n_dec, n_w, n_lanes, n_steps
    )
    _chunk_end(x, lin, n_section, n_full, a2_sum, lost, stats_out, a2_out, loss_out)


@kernel
def run_lanes(
    head,
    c0,
    poles,
    residues,
    r,
    v0,
    zr0,
    vehicle,
    dt,
    n_lead,
    ac_out,
    stick_out,
    dq_out,
    a2_out,
    loss_out,
    series,
    fir,
    down,
    dec_out,
    stats_out,
    counts_out,
):
    """Run vehicles over one track and profile: the lanes of a sweep group's work item, or
    one run.

    head: reversed exact history weights c_H..c_1 (m/N); c0: weight of dQ_n (m/N); poles,
    residues: the recursive tail c_m = Re(Sum_k residues_k poles_k^(m-H-1)), m > H (empty
    for the direct sum; at most :data:`TERMS_CAP` terms), each term's state
    T_k(n) = Sum_{m>H} poles_k^(m-H-1) dQ_{n-m} following T_k(n) = poles_k T_k(n-1) +
    dQ_{n-H-1}: O(terms) a step. r: the profile under the contact point at every step (m);
    v0 = V r'(0) (m/s); zr0 the car body's start relative to the wheel, zc - zw (m; 0 for the
    model's start in equilibrium, other values release the body, as the friction tests do);
    vehicle[lane]: :data:`LANE_FIELDS`. The last
    ac_out.shape[1] steps of the car body acceleration (m/s^2, float64), stick flag (uint8)
    and dQ (N, float64) go to row ``lane`` of ac_out, stick_out, dq_out (the three have one
    width): all a sweep keeps of a lane; a2_out[lane] the switch correction to the trapezoid
    sum of the car body's squared acceleration over the section, the steps after n_lead
    (m^2/s^4, in units of dt; see :func:`_advance`), which makes its RMS second order in dt
    through stick and slip; loss_out[lane] (3 values) the loss of contact over the section
    under Hertzian contact (zeros under linear contact, whose tension the metrics find in
    dQ): the time without contact in steps (each loss and re-contact located inside its
    step by the total compression's linear interpolation), the losses, and the steps that
    end without contact; ``series`` (N_SERIES x n+1, or N_SERIES x 0 for none) receives
    every series of lane 0. The outputs ac_out, stick_out and dq_out may be 0 wide: a sweep
    keeps none of them. Instead, as it steps, the kernel sums the section into
    stats_out[lane] (:data:`STATS_FIELDS`) and filters the car body acceleration of the
    whole run with the odd, symmetric FIR ``fir``, keeping one output in ``down``:
    dec_out[lane, k] = Sum_m fir[m] a[k down - half + m], half = len(fir) // 2, with a = 0
    outside the run, for k < dec_out.shape[1] (0 wide for none); the metrics take a run's
    comfort indices and spectrum from that (:func:`frictionride.comfort.streamed_filter`).
    counts_out[lane] (:data:`COUNT_FIELDS`, zeroed here) counts the steps whose Newton
    solves (a Stribeck slip velocity, a Hertzian contact) did not settle, and the first.

    Lanes are integrated LANE_WIDTH at a time (a chunk): the convolution and the oscillator
    step are vectorised loops over the lanes, with the lanes that switch redone one by one,
    and the lanes under the Stribeck law or Hertzian contact taken by the scalar step at
    every step. The chunks run one after the other; the function holds no GIL (``nogil``),
    so a sweep runs chunks of its groups at once on a pool of threads, each call given its
    chunk's rows. A lane's arithmetic does not depend on its chunk or its place in it, so
    the result is the same whatever the number of threads or the lanes beside it. By
    default every sum is taken in the order the code writes it (no loop reduces across a
    vector, and nothing is contracted), so the result is also the same whatever the CPU
    (:mod:`frictionride._jit`; not so under :data:`PER_LANE_SUMS`).
    """
    if poles.shape[0] > TERMS_CAP:
        raise ValueError("run_lanes takes at most TERMS_CAP exponential terms")
    n_lanes = vehicle.shape[0]
    n_chunks = (n_lanes + LANE_WIDTH - 1) // LANE_WIDTH
    counts_out[:] = 0.0
    for c in range(n_chunks):
        lo = c * LANE_WIDTH
        hi = min(lo + LANE_WIDTH, n_lanes)
        _run_chunk(
            head,
            c0,
            poles,
            residues,
            r,
            v0,
            zr0,
            vehicle[lo:hi],
            dt,
            n_lead,
            ac_out[lo:hi],
            stick_out[lo:hi],
            dq_out[lo:hi],
            a2_out[lo:hi],
            loss_out[lo:hi],
            series,
            fir,
            down,
            dec_out[lo:hi],
            stats_out[lo:hi],
            counts_out[lo:hi],
        )


# --------------------------------------------------------------------------------------------
# Vehicles with several bodies and wheels (frictionride.vehicle): the same model, in matrices

#: Columns of a vehicle's element table, one row per suspension element: spring (N/m),
#: damper (N s/m), friction element on (1.0) or off, its limits at the static load (N), law
#: (:data:`CONSTANT`, :data:`LENOIR`, :data:`STRIBECK`), Lenoir slopes of the limits (N/m),
#: Stribeck velocity (m/s) and exponent.
ELEMENT_FIELDS = (
    "k",
    "c",
    "friction",
    "fs",
    "fk",
    "law",
    "lenoir_fs",
    "lenoir_fk",
    "stribeck_v",
    "stribeck_exp",
)
EK, EC, EFRIC, EFS, EFK, ELAW, ELS, ELK, EVS, EDEX = range(len(ELEMENT_FIELDS))
#: Columns of a vehicle's contact table, one row per wheel: contact stiffness (N/m; of the
#: Hertz law at the static load), Hertzian contact (1.0) or linear, static load (N).
CONTACT_FIELDS = ("kh", "hertz", "q0")
CKH, CHZ, CQ0 = range(len(CONTACT_FIELDS))
#: The order of the vehicle kernel's history sums (:func:`_vehicle_history`) and the form of
#: its step (``events-1``: the switches located inside the step, the contact losses any
#: wheel's; ``-2``: the coupled Hertzian contacts and the Stribeck forces by Newton; ``-3``:
#: the metrics streamed as the kernel steps, :func:`_vehicle_sink`); bump it when either
#: changes, so that a sweep folder never mixes groups of two (part of
#: :func:`frictionride.simulation.arithmetic_record`).
VEHICLE_SUMS_VERSION = "lanes-8-events-3"


@kernel(inline=True)
def _pivot_row(a, col, n):
    """Partial pivoting's row for column col of a[:n, :n]: the row at or below col with
    the largest |a[row, col]|, the first of equals."""
    piv = col
    big = abs(a[col, col])
    for row in range(col + 1, n):
        if abs(a[row, col]) > big:
            big = abs(a[row, col])
            piv = row
    return piv


@kernel(inline=True)
def _swap_rows(a, i, j, width):
    """Rows i and j of a exchanged over their first ``width`` columns."""
    for cc in range(width):
        tmp = a[i, cc]
        a[i, cc] = a[j, cc]
        a[j, cc] = tmp


@kernel(inline=True)
def _take_off(a, row, col, n):
    """Elimination's step: row ``row`` of a[:n, :n] less f times the pivot row col, from
    column col on, f = a[row, col] / a[col, col]; returns f."""
    f = a[row, col] / a[col, col]
    for cc in range(col, n):
        a[row, cc] -= f * a[col, cc]
    return f


@kernel(nrt=False)
def _solve_small(a, b, n):
    """Solve a[:n, :n] x = b[:n] by Gaussian elimination with partial pivoting, in place:
    x is left in b[:n] (a is overwritten). For the few stuck friction elements of a step."""
    for col in range(n):
        piv = _pivot_row(a, col, n)
        if piv != col:
            _swap_rows(a, col, piv, n)
            tmp = b[col]
            b[col] = b[piv]
            b[piv] = tmp
        for row in range(col + 1, n):
            f = _take_off(a, row, col, n)
            b[row] -= f * b[col]
    for col in range(n - 1, -1, -1):
        acc = b[col]
        for cc in range(col + 1, n):
            acc -= a[col, cc] * b[cc]
        b[col] = acc / a[col, col]


@kernel(inline=True)
def _dot_row(mat, row, vec, n):
    """Sum_x mat[row, x] vec[x] over the n coordinates, in order."""
    acc = 0.0
    for x in range(n):
        acc += mat[row, x] * vec[x]
    return acc


def vehicle_shape(brows, prows, orows):
    """The shape token of :func:`run_vehicle_lanes` for a vehicle of these element, contact
    and output rows (each over the coordinates): a tuple of four tuples as long as the
    coordinates, elements, contacts and outputs are many. numba types a tuple by its
    length, so the kernel is compiled (and cached) once per vehicle shape with its sizes as
    constants, and its small loops over them run as straight-line code."""
    if not (brows.shape[1] == prows.shape[1] == orows.shape[1]):
        raise ValueError(
            f"the element, contact and output rows must span the same coordinates: "
            f"{brows.shape}, {prows.shape}, {orows.shape}"
        )
    return tuple((0,) * k for k in (brows.shape[1], brows.shape[0], prows.shape[0], orows.shape[0]))


@kernel(inline=True)
def _vehicle_history(track, history, slot):
    """hist[i, lane] (``history``: the contacts' force ring, the tails' terms, hist;
    ``track``: :func:`_vehicle_steps`'): the part of wheel i's convolution known before this
    step, every lane at once (the lanes share the track, so each weight is loaded once for
    all of them and every loop runs across the lanes). Pair p adds the beam's response to
    wheel pair_j[p]'s force: its tail's own term_len[p] terms (no padding to the longest
    pair's), then its head, dQ_{n-H}..dQ_{n-1} of its own H against heads[p, :H], eight
    weights at a time from the oldest, each eight summed in a fixed order (nothing is
    reassociated: the same bits on any CPU, and each lane's the same as were it alone), in
    explicit vectors with the same order in every lane: the whole head eight lanes at a time
    (:func:`frictionride._vector.head_run8`, each weight broadcast once for two vectors and
    the sums kept in registers; 18-20 % off the wagon's step, 2026-12-25), then four lanes
    at a time (:func:`~frictionride._vector.head_block4`), the lanes left over one by one."""
    heads, head_len, term_len, poles, residues, pair_i, pair_j = track[:7]
    ring, t_re, t_im, hist = history
    n_lanes = hist.shape[1]
    n_vec = n_lanes - n_lanes % VECTOR_WIDTH  # the lanes the vectors take, four at a time
    n_eight = n_lanes - n_lanes % 8  # the lanes whose heads go eight at a time
    n_ring = ring.shape[1] // 2
    hist[:, :] = 0.0
    for p in range(pair_i.shape[0]):
        j = pair_j[p]
        n_terms = term_len[p]
        n_own = head_len[p]
        first = slot - n_own if slot >= n_own else slot - n_own + n_ring
        window = ring[j]
        h = hist[pair_i[p]]
        entry = window[first - 1 if first > 0 else n_ring - 1]
        # the tail's terms, four lanes at a time in explicit vectors (the terms [pair,
        # term, lane], so that a term's four lanes are contiguous), the rest one by one
        for lane in range(0, n_vec, VECTOR_WIDTH):
            tail_block4(h, lane, t_re, t_im, p, poles, residues, n_terms, entry)
        for lane in range(n_vec, n_lanes):
            hv = h[lane]
            ent = entry[lane]
            for k in range(n_terms):
                z = poles[p, k]
                res = residues[p, k]
                a_re = t_re[p, k, lane]
                a_im = t_im[p, k, lane]
                tr = (z.real * a_re + ent) - z.imag * a_im
                ti = z.real * a_im + z.imag * a_re
                t_re[p, k, lane] = tr
                t_im[p, k, lane] = ti
                hv += res.real * tr - res.imag * ti
            h[lane] = hv
        n_blocks = n_own // 8
        wts = heads[p]
        for lane in range(0, n_eight, 8):  # the whole head
            head_run8(h, lane, window, first, wts, n_blocks)
        for ib in range(n_blocks if n_eight < n_lanes else 0):
            m = 8 * ib
            w0, w1, w2, w3 = wts[m], wts[m + 1], wts[m + 2], wts[m + 3]
            w4, w5, w6, w7 = wts[m + 4], wts[m + 5], wts[m + 6], wts[m + 7]
            for lane in range(n_eight, n_vec, VECTOR_WIDTH):
                head_block4(h, lane, window, first + m, w0, w1, w2, w3, w4, w5, w6, w7)
            if n_vec == n_lanes:
                continue
            rows = window[first + m : first + m + 8]
            for lane in range(n_vec, n_lanes):
                h[lane] += (
                    ((w0 * rows[0, lane] + w1 * rows[1, lane]) + w2 * rows[2, lane])
                    + w3 * rows[3, lane]
                ) + (
                    ((w4 * rows[4, lane] + w5 * rows[5, lane]) + w6 * rows[6, lane])
                    + w7 * rows[7, lane]
                )
        for m in range(8 * n_blocks, n_own):
            wm = wts[m]
            rm = window[first + m]
            for lane in range(n_lanes):
                h[lane] += wm * rm[lane]


#: Most switches one step of a vehicle may take (each element's stick -> slip and slip ->
#: stick located in turn, earliest first); a step that needs more refuses its run, as an
#: unsettled one.
EVENTS_CAP = 16


@kernel(inline=True)
def _wheel_load(d, hertz, kh, ch, d0, q0):
    """A wheel's dynamic contact force dQ (N) at its dynamic compression d (m), and its
    derivative in d (N/m): kH d for a linear contact; C_H (d0 + d)^(3/2) - Q0 under Hertz,
    -Q0 in flight (d0 + d <= 0), where the derivative is 0."""
    if hertz == 0.0:
        return kh * d, kh
    if d + d0 > 0.0:
        root = np.sqrt(d0 + d)
        return ch * root * (d0 + d) - q0, 1.5 * ch * root
    return -q0, 0.0


@kernel(nrt=False)
def _coupled_contacts(e0, c0mat, contacts, coef, dq, gaps, jac, res):
    """The contact equations of wheels coupled through the beam at the current step, any of
    them Hertzian, solved together by Newton on the vector of dynamic compressions d:
    d_i = e0_i - Sum_j c0mat[i, j] dQ_j(d_j), with dQ_j = kH_j d_j (linear contact) or
    C_H (d0 + d_j)^(3/2) - Q0 for d0 + d_j > 0 and -Q0 in flight (Hertz; C^1 across the
    contact's edge, so Newton needs no safeguard there), the Jacobian I + c0mat diag(dQ')
    solved at every pass (:func:`_solve_small`). Started from each wheel's own linearised
    solution with the others' forces of the last step (``dq``, overwritten with the
    result), or the flight's where that has no compression. contacts, coef: the lane's
    :data:`CONTACT_FIELDS` and (1/(1 + kH c0_ii), C_H, d0) per wheel. gaps receives every
    wheel's total compression (Hertz; 0 for linear contacts). Returns 1.0 where the passes
    did not settle within NEWTON_PASSES (every wheel's change at most 1e-15 of its
    d0 + |d|), else 0.0."""
    n_c = e0.shape[0]
    d = gaps  # the iterate, d0 + d left in gaps at the end
    for i in range(n_c):
        ei = e0[i]
        for j in range(n_c):
            if j != i:
                ei -= c0mat[i, j] * dq[j]
        d[i] = ei * coef[i, 0]
        if contacts[i, CHZ] != 0.0 and d[i] + coef[i, 2] <= 0.0:
            d[i] = ei + c0mat[i, i] * contacts[i, CQ0]
    miss = 1.0
    for _ in range(NEWTON_PASSES):
        for j in range(n_c):
            dq[j], slope = _wheel_load(
                d[j], contacts[j, CHZ], contacts[j, CKH], coef[j, 1], coef[j, 2], contacts[j, CQ0]
            )
            for i in range(n_c):
                jac[i, j] = (1.0 if i == j else 0.0) + c0mat[i, j] * slope
        for i in range(n_c):
            acc = d[i] - e0[i]
            for j in range(n_c):
                acc += c0mat[i, j] * dq[j]
            res[i] = acc
        _solve_small(jac, res, n_c)
        done = True
        for i in range(n_c):
            d[i] -= res[i]
            if not abs(res[i]) <= 1e-15 * (coef[i, 2] + abs(d[i])):  # (NaN: not settled)
                done = False
        if done:
            miss = 0.0
            break
    for i in range(n_c):
        dq[i], _ = _wheel_load(
            d[i], contacts[i, CHZ], contacts[i, CKH], coef[i, 1], coef[i, 2], contacts[i, CQ0]
        )
        gaps[i] = coef[i, 2] + d[i] if contacts[i, CHZ] != 0.0 else 0.0
    return miss


@kernel(nrt=False)
def _invert(mat, out, a, b):
    """out = mat^-1 (n x n), column by column by :func:`_solve_small` (a, n x n, and b, n:
    its scratch)."""
    n = mat.shape[0]
    for j in range(n):
        for x in range(n):
            for y in range(n):
                a[x, y] = mat[x, y]
            b[x] = 1.0 if x == j else 0.0
        _solve_small(a, b, n)
        for x in range(n):
            out[x, j] = b[x]


@kernel(nrt=False)
def _substep_matrices(mass, damp, brows, h, a_inv, ymat, wmat, amat, sa, sb):
    """The step's matrices (:meth:`frictionride.vehicle.Vehicle.step_matrices`) for a step
    of h: A^-1 with A = M + h/2 B^T C B (``damp``; :func:`_invert`, amat, sa, sb its
    scratch), Y = A^-1 B^T and W = B Y, into a_inv, ymat and wmat. For the rest of a step
    after a switch inside it."""
    n = mass.shape[0]
    for x in range(n):
        for y in range(n):
            amat[x, y] = mass[x, y] + 0.5 * h * damp[x, y]
    _invert(amat, a_inv, sa, sb)
    for x in range(n):
        for e in range(brows.shape[0]):
            acc = 0.0
            for y in range(n):
                acc += a_inv[x, y] * brows[e, y]
            ymat[x, e] = acc
    for e in range(brows.shape[0]):
        for f in range(brows.shape[0]):
            wmat[e, f] = _dot_row(brows, e, ymat[:, f], n)


@kernel(inline=True)
def _hold_stuck(g, base, s, phi, stuck, small, small_b, n_el):
    """The stuck elements' forces (N), into phi: those that hold each stuck element's
    relative acceleration at zero, Sum_f g[e, f] phi_f = base[e] for every stuck e, with
    base the elements' relative accelerations under no friction and the slipping elements'
    phi given (g = W of the step, or B M^-1 B^T at an instant; n_el elements). Returns how
    many stick; stuck[:n_s] lists them."""
    n_s = np.int64(0)  # typed int64 from the start: no second compilation of the solve
    for e in range(n_el):
        if s[e] == 0.0:
            stuck[n_s] = e
            n_s += 1
    for row in range(n_s):
        e = stuck[row]
        acc = base[e]
        for f in range(n_el):
            if s[f] != 0.0:
                acc -= g[e, f] * phi[f]
        small_b[row] = acc
        for cc in range(n_s):
            small[row, cc] = g[e, stuck[cc]]
    if n_s > 0:
        _solve_small(small, small_b, n_s)
        for row in range(n_s):
            phi[stuck[row]] = small_b[row]
    return n_s


@kernel(nrt=False)
def _stribeck_pass(g, work, h, s, phi, el, small, small_b):
    """One Newton pass of the friction forces (N, into phi) where a kinetic force depends on
    its rate (the Stribeck law): every slipping element's F(|r|) linearised at its end rate
    r of the last pass (``work`` row 5), F + F' (|r_new| - |r|) (F' = 0 where that rate is
    not in the slip's direction: the force there is F(0)), solved together with the stuck
    elements' holds. With r_new = work[1] + h/2 (work[4] - g phi) (g = W of the step; rows
    1, 4 the rate's known half and the free rate acceleration, 2-3 the limits), the rows:
    slipping e, phi_e + h/2 F'_e (g phi)_e = s_e (F_e - F'_e |r_e|) + F'_e (work[1, e]
    + h/2 work[4, e]); stuck e, (g phi)_e = work[4, e].  Solved by :func:`_solve_small`."""
    n_el = s.shape[0]
    for e in range(n_el):
        for f in range(n_el):
            small[e, f] = g[e, f]
        if s[e] == 0.0:
            small_b[e] = work[4, e]
            continue
        speed = s[e] * work[5, e]
        force, slope = _kinetic(
            work[2, e], work[3, e], max(speed, 0.0), el[e, ELAW], el[e, EVS], el[e, EDEX]
        )
        if speed <= 0.0:
            speed = 0.0
            slope = 0.0
        for f in range(n_el):
            small[e, f] *= 0.5 * h * slope
        small[e, e] += 1.0
        small_b[e] = s[e] * (force - slope * speed) + slope * (work[1, e] + 0.5 * h * work[4, e])
    _solve_small(small, small_b, n_el)
    for e in range(n_el):
        phi[e] = small_b[e]


@kernel(inline=True)
def _breakaway_fraction(f0, f1, limit):
    """Where in a step a stuck element's force, linear from f0 to f1 (N), reaches its static
    limit (a fraction of the step; 0 if it is past it already at the start)."""
    if _exceeds(f0, limit):
        return 0.0
    lim = limit if f1 > 0.0 else -limit
    th = (lim - f0) / (f1 - f0) if f1 != f0 else 0.0
    return min(max(th, 0.0), 1.0)


@kernel(inline=True)
def _join_fraction(r0, ra0, ra1, h, s, fresh):
    """Where in a step of h a slipping element's relative rate (m/s), quadratic from r0 with
    the rates of change ra0 -> ra1, comes to rest (a fraction of the step; 2.0 for never).
    An element that broke away at the step's start (``fresh``, r0 = 0) comes to rest at the
    quadratic's other root, if it moved off in its direction s at all; else it is held at
    rest, as the eighth's kernel does."""
    if fresh == 0.0:
        return _zero_crossing(r0, ra0, ra1, h) / h
    if s * ra0 > 0.0 and s * (ra0 - ra1) > 0.0:
        return min(2.0 * ra0 / (ra0 - ra1), 1.0)
    return 2.0


@kernel(nrt=False)
def _vehicle_event(lane, first, th, h, model, state, scratch, small_b):
    """The switch of element ``first`` of lane ``lane`` at th h into a step of h: the state
    there from the step's prediction (positions cubic, velocities quadratic, accelerations
    and friction forces linear, from q, v, a, phi0 at its start to afin and phi at its end),
    the element switched (stick -> slip in the direction of its force; slip -> stick, or a
    reversal where it cannot hold), every friction force of the new state (the slipping
    ones kinetic at their rates, the stuck ones holding, :func:`_hold_stuck` with B M^-1 B^T),
    so that the acceleration jumps by -M^-1 B^T (the forces' change), and a join's
    momentum-keeping impulse. q, v, a, s, phi, phi0 of the lane are left at the switch,
    after it; afr the acceleration just before it (the tuples of :func:`_vehicle_steps`)."""
    brows, prows, orows, elements, contacts, mbt, bmb, mass, damp = model
    q, v, a, s, phi, fresh, dq, passes = state
    qn, vs_, rhs, afree, afin, afr, e0, gaps, jac, res_c, work, phi0, stuck, small = scratch
    n = q.shape[1]
    n_el = s.shape[1]
    tau = th * h
    for x in range(n):
        da = afin[x] - a[lane, x]
        q[lane, x] += tau * v[lane, x] + 0.5 * tau * tau * a[lane, x] + da * tau**3 / (6.0 * h)
        v[lane, x] += tau * a[lane, x] + da * tau * tau / (2.0 * h)
        afr[x] = a[lane, x] + th * da
    # the acceleration under no friction, from just before the switch
    for e in range(n_el):
        phi0[e] += th * (phi[lane, e] - phi0[e])
    for x in range(n):
        acc = afr[x]
        for f in range(n_el):
            acc += mbt[lane, x, f] * phi0[f]
        a[lane, x] = acc
    if th > 0.0:
        for e in range(n_el):
            fresh[lane, e] = 0.0
    joined = s[lane, first] != 0.0
    if joined:
        s[lane, first] = 0.0
    else:
        s[lane, first] = 1.0 if phi0[first] > 0.0 else -1.0
        fresh[lane, first] = 1.0
    for _ in range(2):
        for e in range(n_el):
            d = _dot_row(brows, e, q[lane], n)
            work[2, e], work[3, e] = _limits(
                elements[lane, e, EFS],
                elements[lane, e, EFK],
                elements[lane, e, ELS],
                elements[lane, e, ELK],
                d,
            )
            work[4, e] = _dot_row(brows, e, a[lane], n)
            if s[lane, e] != 0.0:
                rate = 0.0 if fresh[lane, e] != 0.0 else s[lane, e] * _dot_row(brows, e, v[lane], n)
                force, _ = _kinetic(
                    work[2, e],
                    work[3, e],
                    max(rate, 0.0),
                    elements[lane, e, ELAW],
                    elements[lane, e, EVS],
                    elements[lane, e, EDEX],
                )
                phi[lane, e] = s[lane, e] * force
        n_s = _hold_stuck(bmb[lane], work[4], s[lane], phi[lane], stuck, small, small_b, n_el)
        if not (joined and _exceeds(phi[lane, first], work[2, first])):
            break
        # it cannot hold: a reversal, slipping from rest the way its force pulls
        s[lane, first] = 1.0 if phi[lane, first] > 0.0 else -1.0
        fresh[lane, first] = 1.0
        joined = False
    for x in range(n):
        acc = a[lane, x]
        for f in range(n_el):
            acc -= mbt[lane, x, f] * phi[lane, f]
        a[lane, x] = acc
    for e in range(n_el):
        phi0[e] = phi[lane, e]
    if joined:
        # the join's impulse: every stuck element's rate exactly zero, momentum kept
        for row in range(n_s):
            small_b[row] = _dot_row(brows, stuck[row], v[lane], n)
            for cc in range(n_s):
                small[row, cc] = bmb[lane, stuck[row], stuck[cc]]
        _solve_small(small, small_b, n_s)
        for x in range(n):
            acc = 0.0
            for row in range(n_s):
                acc += mbt[lane, x, stuck[row]] * small_b[row]
            v[lane, x] -= acc


@kernel
def _contact_setup(c0s, pair_i, pair_j, contacts):
    """The contact equations' constants, made once: ``c0mat`` the wheels' coupling at the
    current step (the track's: every lane's) and whether it couples any two wheels; per lane
    and wheel ``coef`` = (1/(1 + kH c0_ii), C_H, d0), Hertz's constant and static
    compression as the lanes kernel's; per lane whether it solves its contacts directly
    (``direct``: coupled, and every contact linear) and then ``lin_inv`` = (I + K_H C0)^-1
    (uncoupled wheels keep each one's own quotient)."""
    n_lanes = contacts.shape[0]
    n_c = contacts.shape[1]
    c0mat = np.zeros((n_c, n_c))
    for p in range(pair_i.shape[0]):
        c0mat[pair_i[p], pair_j[p]] += c0s[p]
    coupled = False
    for i in range(n_c):
        for j in range(n_c):
            if i != j and c0mat[i, j] != 0.0:
                coupled = True
    coef = np.empty((n_lanes, n_c, 3))
    for lane in range(n_lanes):
        for i in range(n_c):
            d0 = 1.5 * contacts[lane, i, CQ0] / contacts[lane, i, CKH]
            coef[lane, i, 0] = 1.0 / (1.0 + contacts[lane, i, CKH] * c0mat[i, i])
            coef[lane, i, 1] = contacts[lane, i, CQ0] / (d0 * np.sqrt(d0))
            coef[lane, i, 2] = d0
    direct = np.zeros(n_lanes, dtype=np.bool_)
    lin_inv = np.zeros((n_lanes, n_c, n_c))
    lin = np.empty((n_c, n_c))
    col = np.empty((n_c, n_c))
    rhs_c = np.empty(n_c)
    for lane in range(n_lanes):
        linear = True
        for i in range(n_c):
            if contacts[lane, i, CHZ] != 0.0:
                linear = False
        direct[lane] = coupled and linear
        if not direct[lane]:
            continue
        for i in range(n_c):
            for j in range(n_c):
                lin[i, j] = (1.0 if i == j else 0.0) + contacts[lane, i, CKH] * c0mat[i, j]
        _invert(lin, lin_inv[lane], col, rhs_c)
    return c0mat, coupled, coef, direct, lin_inv


@kernel
def _vehicle_start(q_start, v_start, elements, n_c):
    """Every lane's state at the start: coordinates, rates, accelerations (0), stick (0) or
    slip (+-1) of every element (stuck where it has friction with a static limit), its
    friction force, the element broken away at the state's instant (``fresh``), every
    contact's force; and each lane's friction passes (``passes``: NEWTON_PASSES where a
    kinetic force depends on its rate, the Stribeck law; else one)."""
    n_lanes = elements.shape[0]
    n = q_start.shape[0]
    n_el = elements.shape[1]
    q = np.empty((n_lanes, n))
    v = np.empty((n_lanes, n))
    a = np.zeros((n_lanes, n))
    s = np.empty((n_lanes, n_el))
    phi = np.zeros((n_lanes, n_el))
    fresh = np.zeros((n_lanes, n_el))
    dq = np.zeros((n_lanes, n_c))
    passes = np.ones(n_lanes, dtype=np.int64)
    for lane in range(n_lanes):
        el = elements[lane]
        for x in range(n):
            q[lane, x] = q_start[x]
            v[lane, x] = v_start[x]
        for e in range(n_el):
            fs0, _ = _limits(el[e, EFS], el[e, EFK], el[e, ELS], el[e, ELK], 0.0)
            s[lane, e] = 0.0 if (el[e, EFRIC] != 0.0 and fs0 > 0.0) else 1.0
            if el[e, ELAW] == STRIBECK:
                passes[lane] = NEWTON_PASSES
    return q, v, a, s, phi, fresh, dq, passes


@kernel(inline=True)
def _first_outputs(
    q, s, coef, contacts, acc_out, dq_out, gap_out, stick_out, a2_out, coords_out, w_out, ff_out
):
    """The outputs at the start (step 0): at rest, every contact at its static load (its
    total compression d0 under Hertz), the elements' stick flags; the coordinates of lane 0
    where coords_out is not 0 wide."""
    n_lanes = s.shape[0]
    n = q.shape[1]
    n_el = s.shape[1]
    n_c = contacts.shape[1]
    n_o = acc_out.shape[1]
    for lane in range(n_lanes):
        for o in range(n_o):
            acc_out[lane, o, 0] = 0.0
            a2_out[lane, o] = 0.0
        for i in range(n_c):
            dq_out[lane, i, 0] = 0.0
            if gap_out.shape[2] > 0:
                gap_out[lane, i, 0] = coef[lane, i, 2] if contacts[lane, i, CHZ] != 0.0 else 0.0
        for e in range(n_el):
            stick_out[lane, e, 0] = 1 if s[lane, e] == 0.0 else 0
    if coords_out.shape[1] > 0:
        for x in range(n):
            coords_out[x, 0] = q[0, x]
        for i in range(n_c):
            w_out[i, 0] = 0.0
        for e in range(n_el):
            ff_out[e, 0] = 0.0


#: A vehicle's streamed sums, per lane and car body output or wheel (:func:`_stream_row`):
#: the four partials of the sum and of the sum of squares (sample j of the section into
#: partial j % 4), the last n % 4 samples, kept to be added after them (the order of
#: :func:`frictionride.metrics._section_stats`, so that the sums have the bits of the same
#: run's stored series), the first and the last sample, the extremes (which skip NaN).
# fmt: off
(V_T0, V_T1, V_T2, V_T3, V_S0, V_S1, V_S2, V_S3, V_R0, V_R1, V_R2, V_FIRST, V_LAST, V_MAX,
 V_MIN) = range(15)
# fmt: on
N_VSUMS = 15
#: The totals of a vehicle's streamed sums (:func:`_stream_totals`), per lane and car body
#: output, then per lane and wheel: over the section, the sum and the sum of squares
#: (m/s^2 and m^2/s^4, or N and N^2), the first and last sample, the largest and smallest.
SUM_FIELDS = ("sum", "sum_sq", "first", "last", "max", "min")
#: What a vehicle's streamed loss of contact counts over the section, per lane: a row per
#: wheel (:func:`count_loss`, from the wheel's total compression under Hertzian contact, Q0
#: + dQ under linear, linear between samples), then the vehicle's (:func:`union_loss`: any
#: wheel out of contact).
LOSS_FIELDS = ("time_steps", "events", "samples")


@kernel(inline=True)
def _stream_partial(sums, k, value, j):
    """Sample j of a section into partial j % 4 of the streamed sums ``sums[k]`` (V_*)."""
    p = j & 3
    sums[k, V_T0 + p] += value
    sums[k, V_S0 + p] += value * value


@kernel(nrt=False)
def _stream_row(sums, k, values, c_lo, c_hi, j_lo, n_full):
    """Samples values[c_lo:c_hi] (c_lo < c_hi), samples j_lo.. of a section, into the
    streamed sums ``sums[k]`` (V_*): the first ``n_full`` samples of the section go into the
    four partials, the rest (at most three) are kept. Along the samples, four at a time
    once j is a multiple of 4: each partial takes its samples in the order of j, as
    sample by sample, so the sums have the same bits; the extremes after them, in the same
    order. Not inlined: called a few times a block, compiled once for every vehicle shape."""
    if j_lo == 0:
        sums[k, V_FIRST] = values[c_lo]
        sums[k, V_MAX] = values[c_lo]
        sums[k, V_MIN] = values[c_lo]
    c_mid = min(c_hi, c_lo + max(n_full - j_lo, 0))  # the samples into the partials
    col = c_lo
    while col < c_mid and (j_lo + col - c_lo) & 3 != 0:
        _stream_partial(sums, k, values[col], j_lo + col - c_lo)
        col += 1
    t0, t1, t2, t3 = sums[k, V_T0], sums[k, V_T1], sums[k, V_T2], sums[k, V_T3]
    s0, s1, s2, s3 = sums[k, V_S0], sums[k, V_S1], sums[k, V_S2], sums[k, V_S3]
    while col + 4 <= c_mid:
        a0, a1, a2, a3 = values[col], values[col + 1], values[col + 2], values[col + 3]
        t0, t1, t2, t3 = t0 + a0, t1 + a1, t2 + a2, t3 + a3
        s0, s1, s2, s3 = s0 + a0 * a0, s1 + a1 * a1, s2 + a2 * a2, s3 + a3 * a3
        col += 4
    sums[k, V_T0], sums[k, V_T1], sums[k, V_T2], sums[k, V_T3] = t0, t1, t2, t3
    sums[k, V_S0], sums[k, V_S1], sums[k, V_S2], sums[k, V_S3] = s0, s1, s2, s3
    while col < c_mid:
        _stream_partial(sums, k, values[col], j_lo + col - c_lo)
        col += 1
    for c in range(c_mid, c_hi):
        sums[k, V_R0 + j_lo + c - c_lo - n_full] = values[c]
    hi, lo = sums[k, V_MAX], sums[k, V_MIN]
    for c in range(c_lo, c_hi):
        hi = max(values[c], hi)
        lo = min(values[c], lo)
    sums[k, V_MAX], sums[k, V_MIN] = hi, lo
    sums[k, V_LAST] = values[c_hi - 1]


@kernel(nrt=False)
def _stick_row(esum, row, flags, c_lo, c_hi):
    """An element's stick flags flags[c_lo:c_hi], samples of the section, into esum[row]:
    the samples that stick, the stick -> slip transitions (from the last flag, 0 before the
    section), the last flag."""
    prev = esum[row, 2]
    n_stick = 0.0
    n_slip = 0.0
    for c in range(c_lo, c_hi):
        flag = 1.0 if flags[c] != 0 else 0.0
        n_stick += flag
        n_slip += prev * (1.0 - flag)
        prev = flag
    esum[row, 0] += n_stick
    esum[row, 1] += n_slip
    esum[row, 2] = prev


@kernel(inline=True)
def _wheel_gap(contacts, lane, i, hertz, dq_blk, gap_blk, col):
    """Wheel i's gap at column col of a block: its total compression under Hertzian contact
    (m), Q0 + dQ under linear (N); in contact where > 0."""
    if hertz and contacts[lane, i, CHZ] != 0.0:
        return gap_blk[lane, i, col]
    return contacts[lane, i, CQ0] + dq_blk[lane, i, col]


@kernel(nrt=False)
def _loss_block(lost, lane, contacts, hertz, dq_blk, gap_blk, g, c_lo, c_hi, j_lo):
    """Lane ``lane``'s loss of contact over columns c_lo:c_hi of a block, samples j_lo..
    of the section: each wheel's (:func:`count_loss`) and the vehicle's (:func:`union_loss`),
    from the wheels' gaps (:func:`_wheel_gap`), the last two samples in g (lane's
    ``gpair``). Sample by sample only where a wheel is out of contact at some sample of the
    block or at the one before; else nothing is counted, and only the last sample kept.
    Like :func:`_stream_row` and :func:`_stick_row`, compiled once for every vehicle shape
    (its number of wheels read from ``g``, not a constant of the compiled code)."""
    n_c = g.shape[0]
    out = False
    for i in range(n_c):
        out |= j_lo > 0 and g[i, 1 - (j_lo & 1)] <= 0.0
        for col in range(c_lo, c_hi):
            out |= _wheel_gap(contacts, lane, i, hertz, dq_blk, gap_blk, col) <= 0.0
    if not out:
        now = (j_lo + c_hi - 1 - c_lo) & 1
        for i in range(n_c):
            g[i, now] = _wheel_gap(contacts, lane, i, hertz, dq_blk, gap_blk, c_hi - 1)
        return
    for col in range(c_lo, c_hi):
        j = j_lo + col - c_lo
        now = j & 1
        for i in range(n_c):
            gi = _wheel_gap(contacts, lane, i, hertz, dq_blk, gap_blk, col)
            if j > 0:
                count_loss(lost, lane * (n_c + 1) + i, g[i, 1 - now], gi)
            g[i, now] = gi
        union_loss(lost, lane * (n_c + 1) + n_c, g, 1 - now, now, j == 0, n_c)


@kernel(inline=True)
def _stream_totals(sums, n_rest, out):
    """The totals (:data:`SUM_FIELDS`) of the streamed sums, row lane * n_k + k of
    ``sums`` into out[lane, k] (n_k = out.shape[1])."""
    n_k = out.shape[1]
    for row in range(sums.shape[0]):
        lane = row // n_k
        k = row - lane * n_k
        total = (sums[row, V_T0] + sums[row, V_T1]) + (sums[row, V_T2] + sums[row, V_T3])
        sum_sq = (sums[row, V_S0] + sums[row, V_S1]) + (sums[row, V_S2] + sums[row, V_S3])
        for i in range(n_rest):
            total += sums[row, V_R0 + i]
            sum_sq += sums[row, V_R0 + i] * sums[row, V_R0 + i]
        out[lane, k, 0] = total
        out[lane, k, 1] = sum_sq
        out[lane, k, 2] = sums[row, V_FIRST]
        out[lane, k, 3] = sums[row, V_LAST]
        out[lane, k, 4] = sums[row, V_MAX]
        out[lane, k, 5] = sums[row, V_MIN]


@kernel(inline=True)
def _filter_start(half, down):
    """Sample 0's place in the streamed filter (:func:`_filter_sample`): (0 + half) = k_hi
    down + phase; the outputs under way (a row for each output a sample can reach, and one
    to spare), and k_hi's row among them."""
    n_pend = (2 * half) // down + 2
    k_hi = half // down
    return n_pend, half - k_hi * down, k_hi, k_hi % n_pend


@kernel(nrt=False)
def _vehicle_sink(shape, contacts, step0, n_cols, n_lead, blocks, stream, outs):
    """Steps step0 .. step0 + n_cols - 1 of a vehicle run, as the kernel wrote them into its
    block of outputs (the outputs' accelerations, the contacts' dQ and total compressions,
    the elements' stick flags, each [lane, row, step - step0]), into the run's streamed
    metrics (``blocks``, ``stream`` and ``outs``: :func:`_vehicle_steps`' tuples): every
    output's acceleration through the anti-alias filter (every sample of the run,
    :func:`_filter_sample`, the filter's place in ``fstate``: phase, k_hi, its row, the
    decimation; ``cur`` the sample across the outputs, ``pend`` the outputs under way), and
    over the section (the samples from n_lead on, the first ``n_full`` of them into the
    partials): the outputs' and wheels' sums (:func:`_stream_row`), each wheel's and the
    vehicle's loss of contact (:func:`count_loss`, :func:`union_loss`, from a wheel's total
    compression under Hertzian contact and Q0 + dQ under linear, the last two samples of each in ``gpair[lane]``), and every element's
    samples that stick and stick -> slip transitions (``esum``: the two, and the last flag).
    ``shape``: the vehicle's (:func:`vehicle_shape`), its sizes constants of the compiled
    code."""
    acc_blk, dq_blk, gap_blk, stick_blk = blocks[0], blocks[1], blocks[2], blocks[3]
    sums, lost, esum, gpair, pend, cur, fstate, n_full = stream[:8]
    fir, dec_out = outs[0], outs[2]
    n_lanes = acc_blk.shape[0]
    n_el, n_c, n_o = len(shape[1]), len(shape[2]), len(shape[3])
    n_dec = dec_out.shape[1]
    if n_dec > 0:
        n_w = n_lanes * n_o
        n_pend = pend.shape[0]
        phase, k_hi, row_hi = fstate[0], fstate[1], fstate[2]
        for col in range(n_cols):
            for lane in range(n_lanes):
                for o in range(n_o):
                    cur[0, lane * n_o + o] = acc_blk[lane, o, col]
            if step0 + col > 0:
                phase, k_hi, row_hi = _filter_next(phase, k_hi, row_hi, fstate[3], n_pend)
            _filter_sample(
                pend, cur, 0, fir, dec_out, phase, k_hi, row_hi, fstate[3], n_dec, n_w, n_w
            )
        fstate[0], fstate[1], fstate[2] = phase, k_hi, row_hi
    hertz = gap_blk.shape[2] > 0
    c_lo = max(0, n_lead - step0)  # the block's first column in the section
    if c_lo >= n_cols:
        return
    j_lo = step0 + c_lo - n_lead
    for lane in range(n_lanes):
        for o in range(n_o):
            k = lane * (n_o + n_c) + o
            _stream_row(sums, k, acc_blk[lane, o], c_lo, n_cols, j_lo, n_full)
        for i in range(n_c):
            k = lane * (n_o + n_c) + n_o + i
            _stream_row(sums, k, dq_blk[lane, i], c_lo, n_cols, j_lo, n_full)
        _loss_block(lost, lane, contacts, hertz, dq_blk, gap_blk, gpair[lane], c_lo, n_cols, j_lo)
        for e in range(n_el):
            _stick_row(esum, lane * n_el + e, stick_blk[lane, e], c_lo, n_cols)


# run_vehicle_lanes makes the run's arrays (:func:`_contact_setup`, :func:`_vehicle_start`,
# :func:`_first_outputs`) and hands them, in tuples, to :func:`_vehicle_steps`, which is
# compiled without numba's reference counting (``nrt=False``, :mod:`frictionride._jit`) and
# so is every function the step calls out of line. That is what lets each lane's step be
# written as functions of one job each, inlined (the ``_lane_*`` functions
# :func:`_vehicle_steps` calls): with reference counting, every view of a numba array, and
# every array passed to an inlined function, counted a reference atomically when made and when
# dropped, and at every step of every lane that cost more than the step's arithmetic
# (measured: the bogie 1.5x slower in four inlined functions, the one-wheel vehicle's step
# 2-3x as long in six), so the step had been one loop of some 300 lines. Without it, the
# same step in functions takes the same bits and no more time than that loop did (the wagon
# 5-10 % less, the bogie within the machine's noise; 2026-12-24, alternated).
# The price was compilation, about twice as long per vehicle shape (docs/changelog.md),
# since taken back: run_vehicle_lanes is plain Python (compiled, it had cost a second LLVM
# pass over the whole step, linked into it) and the step's loop over switches is written in
# _vehicle_steps itself. The switches, a few steps in a hundred, are separate calls
# (:func:`_vehicle_event`).


def _vehicle_matrices(a_inv, ymat, wmat):
    """The step's matrices of every lane (:func:`run_vehicle_lanes`), with a last slot for
    the rest of a step after a switch (:func:`_substep_matrices`), and that step's scratch:
    (A^-1, Y, W, the last slot's index, and the scratch A, S_a, s_b)."""
    n_lanes, n, n_el = ymat.shape
    mats_a = np.empty((n_lanes + 1, n, n))
    mats_y = np.empty((n_lanes + 1, n, n_el))
    mats_w = np.empty((n_lanes + 1, n_el, n_el))
    mats_a[:n_lanes] = a_inv
    mats_y[:n_lanes] = ymat
    mats_w[:n_lanes] = wmat
    return mats_a, mats_y, mats_w, n_lanes, np.empty((n, n)), np.empty((n, n)), np.empty(n)


def _vehicle_scratch(n, n_el, n_c, n_o):
    """A step's scratch, reused lane after lane (:func:`_vehicle_steps`), for n coordinates,
    n_el elements, n_c contacts and n_o outputs: the coordinates' vectors, the contacts'
    system, the friction's work rows, stuck set and small system; then the outputs'."""
    vectors = tuple(np.empty(n) for _ in range(6))  # qn, vs, rhs, afree, afin, afr
    contacts = (np.empty(n_c), np.zeros(n_c), np.empty((n_c, n_c)), np.empty(n_c))
    friction = (
        np.zeros((9, n_el)),
        np.empty(n_el),
        np.empty(n_el, dtype=np.int64),
        np.empty((n_el, n_el)),
    )
    outputs = (np.empty(n_el), np.empty(n_o), np.empty(n_o), np.empty(n_o))
    return vectors + contacts + friction, outputs


def _vehicle_streams(n_lanes, n_el, n_c, n_o, n_section, fir, down):
    """The streamed metrics' state (:func:`_vehicle_sink`; a section of n_section >= 1
    samples): the outputs' and wheels' sums, the losses of contact, the elements' stick
    counts, the wheels' last gaps, the filter's outputs under way and its place."""
    n_pend, phase0, k_hi0, row0 = _filter_start(fir.shape[0] // 2, down)
    return (
        np.zeros((n_lanes * (n_o + n_c), N_VSUMS)),
        np.zeros((n_lanes * (n_c + 1), 3)),
        np.zeros((n_lanes * n_el, 3)),
        np.zeros((n_lanes, n_c, 2)),
        np.zeros((n_pend, n_lanes * n_o)),
        np.zeros((1, n_lanes * n_o)),
        np.array([phase0, k_hi0, row0, down]),
        (n_section // 4) * 4,
        n_section,
    )


def run_vehicle_lanes(
    shape,
    heads,
    head_len,
    term_len,
    c0s,
    poles,
    residues,
    pair_i,
    pair_j,
    r,
    q_start,
    v_start,
    brows,
    prows,
    orows,
    elements,
    contacts,
    a_inv,
    ymat,
    wmat,
    mbt,
    bmb,
    mass,
    damp,
    dt,
    n_lead,
    acc_out,
    dq_out,
    gap_out,
    stick_out,
    a2_out,
    coords_out,
    w_out,
    ff_out,
    fir,
    down,
    dec_out,
    sums_out,
    loss_out,
    stick_sums_out,
    counts_out,
):
    """Run vehicles of several bodies and wheels (:mod:`frictionride.vehicle`) over one
    track and profile, the lanes (vehicles) side by side: every step takes the coupled
    history of every lane at once (:func:`_vehicle_history`), then each lane's step. It
    makes the run's arrays; the steps themselves are :func:`_vehicle_steps` (the comment
    above says why).

    The step is the lanes kernel's, in matrices: velocity Verlet with the positions
    explicit, the dampers trapezoidal, each wheel's contact equation implicit in its force
    (:func:`_contact`, the wheels' equations coupled through the beam's weights at the
    current step and solved together: linear contacts directly, Hertzian ones by Newton on
    the vector, :func:`_coupled_contacts`), the friction limits of :func:`_limits` and
    :func:`_kinetic` (Stribeck's forces by Newton, :func:`_stribeck_pass`). A stuck element
    holds its deflection's acceleration at zero, its force found with the
    other stuck ones' (:func:`_hold_stuck`, with W = B A^-1 B^T). Stick and slip switch
    inside the step, as the lanes kernel's: the step is first taken in the states it starts
    in; where a stuck element's force (linear over the step) passes its static limit, or a
    slipping element's rate (quadratic) comes to rest, the earliest such switch is taken
    there (:func:`_vehicle_event`) and the rest of the step is taken again from it in the
    new states, with the matrices of the shorter step (:func:`_substep_matrices`), until a
    step's rest switches nothing. The car body outputs' acceleration jumps at a switch, so
    the trapezoid of its square is split there: a2_out[lane, o] sums over the section (the
    steps after n_lead) what the splits add to the plain trapezoid (m^2/s^4, in units of
    dt), as the lanes kernel's a2 does.

    ``shape`` (:func:`vehicle_shape`) makes the numbers of coordinates, elements, contacts
    and outputs constants of the compiled code: the kernel is compiled once per vehicle
    shape (the one-wheel vehicle, the bogie, the wagon), its loops over them unrolled.

    Convolution: pair p adds to the history of wheel pair_i[p] the beam's response to
    wheel pair_j[p]'s force: heads[p, :head_len[p]] its exact weights c_H..c_1 (reversed,
    H = head_len[p], each pair its own), c0s[p] the weight of the current force, poles[p],
    residues[p, :term_len[p]] the terms of its tail, c_m = Re Sum_k residues_k
    poles_k^(m-H-1) for m > H. r[i]: the profile under wheel i at every step (m);
    q_start, v_start the coordinates and their rates at the start; brows, prows, orows the
    elements', contacts' and outputs' rows over the coordinates; elements[lane],
    contacts[lane] the tables of :data:`ELEMENT_FIELDS`, :data:`CONTACT_FIELDS`; a_inv,
    ymat, wmat, mbt, bmb[lane] the step's matrices (:meth:`frictionride.vehicle.Vehicle.
    step_matrices`), mass and damp[lane] M and B^T C B.

    Out, per lane: the metrics' sums, streamed as the run steps through a block of its
    steps at a time (acc_out, dq_out, gap_out, stick_out: [lane, row, step % width], the
    outputs' accelerations (m/s^2), the contacts' dQ (N) and total compression (m, Hertz; 0
    for linear contacts; where gap_out is not 0 wide), the elements' stick flags; a block as
    wide as the run keeps the whole run), taken by :func:`_vehicle_sink` as each block
    fills: dec_out[lane * n_o + o] every output's acceleration through the anti-alias
    filter ``fir``, one sample in ``down`` (none where dec_out is 0 wide); over the
    section, sums_out[lane] (:data:`SUM_FIELDS`) the outputs' then the wheels' sums,
    loss_out[lane] (:data:`LOSS_FIELDS`) each wheel's then the vehicle's loss of contact,
    stick_sums_out[lane, e] element e's samples that stick and its stick -> slip
    transitions; counts_out[lane] (:data:`COUNT_FIELDS`, then the first step of each); and
    for lane 0, where coords_out is not 0 wide, the coordinates, the rail's deflection under
    every wheel (m) and the friction forces (N) at every step.

    The prediction across the lanes (:func:`_vehicle_predict_rows`) holds ROW_LANES lanes:
    more are run ROW_LANES at a time, with the same bits (the lanes are independent)."""
    n_lanes = elements.shape[0]
    # the sizes, constants of the compiled kernel (:func:`vehicle_shape`)
    n, n_el, n_c, n_o = len(shape[0]), len(shape[1]), len(shape[2]), len(shape[3])
    if n_lanes > ROW_LANES:
        for lo in range(0, n_lanes, ROW_LANES):
            part = slice(lo, lo + ROW_LANES)
            rec = slice(None) if lo == 0 else slice(0, 0)  # lane 0's recorded series
            run_vehicle_lanes(
                shape, heads, head_len, term_len, c0s, poles, residues, pair_i, pair_j, r,
                q_start, v_start, brows, prows, orows, elements[part], contacts[part],
                a_inv[part], ymat[part], wmat[part], mbt[part], bmb[part], mass[part],
                damp[part], dt, n_lead, acc_out[part], dq_out[part], gap_out[part],
                stick_out[part], a2_out[part], coords_out[:, rec], w_out[:, rec],
                ff_out[:, rec], fir, down, dec_out[lo * n_o : (lo + ROW_LANES) * n_o],
                sums_out[part], loss_out[part], stick_sums_out[part], counts_out[part],
            )  # fmt: skip
        return
    n_pairs = pair_i.shape[0]
    n_ring = heads.shape[1] + 1
    n_steps = r.shape[1] - 1
    c0mat, coupled, coef, direct, lin_inv = _contact_setup(c0s, pair_i, pair_j, contacts)
    q, v, a, s, phi, fresh, dq, passes = _vehicle_start(q_start, v_start, elements, n_c)
    _first_outputs(
        q, s, coef, contacts, acc_out, dq_out, gap_out, stick_out, a2_out, coords_out, w_out, ff_out
    )
    # the history: every contact's forces (a doubled ring, lanes last), the tails' terms
    n_terms = poles.shape[1]
    history = (
        np.zeros((n_c, 2 * n_ring, n_lanes)),
        np.zeros((n_pairs, n_terms, n_lanes)),
        np.zeros((n_pairs, n_terms, n_lanes)),
        np.empty((n_c, n_lanes)),
    )
    mats = _vehicle_matrices(a_inv, ymat, wmat)
    state = (q, v, a, s, phi, fresh, dq, passes)
    setup = (c0mat, coupled, coef, direct, lin_inv)
    _vehicle_steps(
        shape,
        (heads, head_len, term_len, poles, residues, pair_i, pair_j, r),
        (brows, prows, orows, elements, contacts, mbt, bmb, mass, damp),
        setup,
        mats,
        state,
        *_vehicle_scratch(n, n_el, n_c, n_o),
        history,
        _vehicle_streams(n_lanes, n_el, n_c, n_o, n_steps + 1 - n_lead, fir, down),
        dt,
        n_lead,
        (acc_out, dq_out, gap_out, stick_out, a2_out, coords_out, w_out, ff_out),
        (fir, down, dec_out, sums_out, loss_out, stick_sums_out, counts_out),
        _vehicle_prediction(shape, mats, setup, elements, contacts, brows, prows, state),
    )


@kernel(inline=True)
def _lane_contacts(lane, step, h, shape, model, setup, state, scratch, hist, r, counts_out):
    """Lane ``lane``'s wheels at the end of a step of length h: the positions (qn) and the
    dampers' known half (vs_) of velocity Verlet, then the contact forces dq[lane], coupled
    through the beam: linear contacts solved directly, (I + K_H C0) dQ = K_H e, by the
    lane's inverse; with Hertzian ones by Newton on the vector (:func:`_coupled_contacts`);
    uncoupled ones each by its own (:func:`_contact`)."""
    n, n_c = len(shape[0]), len(shape[2])
    brows, prows, orows, elements, contacts, mbt, bmb, mass, damp = model
    c0mat, coupled, coef, direct, lin_inv = setup
    q, v, a, s, phi, fresh, dq, passes = state
    qn, vs_, rhs, afree, afin, afr, e0, gaps, jac, res_c, work, phi0, stuck, small = scratch
    for x in range(n):
        qn[x] = _verlet_position(q[lane, x], v[lane, x], a[lane, x], h)
        vs_[x] = v[lane, x] + 0.5 * h * a[lane, x]
    for i in range(n_c):
        e0[i] = _dot_row(prows, i, qn, n) - hist[i, lane] - r[i, step]
    miss = 0.0
    if direct[lane]:
        for i in range(n_c):
            acc = 0.0
            for j in range(n_c):
                acc += lin_inv[lane, i, j] * (contacts[lane, j, CKH] * e0[j])
            dq[lane, i] = acc
    elif coupled:
        miss = _coupled_contacts(e0, c0mat, contacts[lane], coef[lane], dq[lane], gaps, jac, res_c)
    else:
        for i in range(n_c):
            dq[lane, i], gaps[i], missed = _contact(
                e0[i],
                contacts[lane, i, CKH],
                coef[lane, i, 0],
                contacts[lane, i, CHZ],
                coef[lane, i, 1],
                coef[lane, i, 2],
                contacts[lane, i, CQ0],
                c0mat[i, i],
            )
            miss = max(miss, missed)
    if miss != 0.0:
        _count_unsettled(counts_out, lane, 1, step)


@kernel(inline=True)
def _lane_free(lane, h, mi, shape, model, mats, state, scratch):
    """The accelerations before the friction (afree): springs at q_n, dampers at the
    trapezoid's known half, contacts; and per element (``work`` rows 0-5) the deflection,
    its known rate, the static and kinetic limits, the free deflection's acceleration and
    the rate at the step's end it gives."""
    n, n_el, n_c = len(shape[0]), len(shape[1]), len(shape[2])
    brows, prows, orows, elements, contacts, mbt, bmb, mass, damp = model
    mats_a, mats_y, mats_w, rest, amat, sa, sb = mats
    q, v, a, s, phi, fresh, dq, passes = state
    qn, vs_, rhs, afree, afin, afr, e0, gaps, jac, res_c, work, phi0, stuck, small = scratch
    for e in range(n_el):
        work[0, e] = _dot_row(brows, e, qn, n)
        work[1, e] = _dot_row(brows, e, vs_, n)
        work[2, e], work[3, e] = _limits(
            elements[lane, e, EFS],
            elements[lane, e, EFK],
            elements[lane, e, ELS],
            elements[lane, e, ELK],
            work[0, e],
        )
    for x in range(n):
        acc = 0.0
        for e in range(n_el):
            acc -= brows[e, x] * (
                elements[lane, e, EK] * work[0, e] + elements[lane, e, EC] * work[1, e]
            )
        for i in range(n_c):
            acc -= prows[i, x] * dq[lane, i]
        rhs[x] = acc
    for x in range(n):
        acc = 0.0
        for y in range(n):
            acc += mats_a[mi, x, y] * rhs[y]
        afree[x] = acc
    for e in range(n_el):
        work[4, e] = _dot_row(brows, e, afree, n)
        work[5, e] = work[1, e] + 0.5 * h * work[4, e]


@kernel(inline=True)
def _lane_friction(lane, step, h, mi, shape, model, mats, state, scratch, small_b, counts_out):
    """The friction forces phi[lane] in the states the step is taken in, the slipping ones
    kinetic at their end rates, the stuck ones holding (``work`` rows 6-8); where the
    Stribeck law makes a kinetic force depend on its rate, by Newton passes
    (:func:`_stribeck_pass`); then the accelerations at the step's end (afin)."""
    n, n_el = len(shape[0]), len(shape[1])
    brows, prows, orows, elements, contacts, mbt, bmb, mass, damp = model
    mats_a, mats_y, mats_w, rest, amat, sa, sb = mats
    q, v, a, s, phi, fresh, dq, passes = state
    qn, vs_, rhs, afree, afin, afr, e0, gaps, jac, res_c, work, phi0, stuck, small = scratch
    settled = False
    for _ in range(passes[lane]):
        n_s = 0
        for e in range(n_el):
            work[6, e] = phi[lane, e]
            if s[lane, e] == 0.0:
                n_s += 1
            elif passes[lane] == 1:
                force, _ = _kinetic(
                    work[2, e],
                    work[3, e],
                    max(s[lane, e] * work[5, e], 0.0),
                    elements[lane, e, ELAW],
                    elements[lane, e, EVS],
                    elements[lane, e, EDEX],
                )
                phi[lane, e] = s[lane, e] * force
        if passes[lane] > 1:
            _stribeck_pass(mats_w[mi], work, h, s[lane], phi[lane], elements[lane], small, small_b)
        elif n_s > 0:
            _hold_stuck(mats_w[mi], work[4], s[lane], phi[lane], stuck, small, small_b, n_el)
        moved = 0.0
        size = 0.0
        for e in range(n_el):
            acc = work[4, e]
            for f in range(n_el):
                acc -= mats_w[mi, e, f] * phi[lane, f]
            work[8, e] = acc
            work[5, e] = work[1, e] + 0.5 * h * work[8, e]
            if s[lane, e] != 0.0:
                moved = max(moved, abs(phi[lane, e] - work[6, e]))
                size = max(size, abs(phi[lane, e]))
        if passes[lane] == 1 or moved <= 1e-13 * size:  # (NaN: not settled)
            settled = True
            break
    if not settled:
        _count_unsettled(counts_out, lane, 0, step)
    for x in range(n):
        acc = afree[x]
        for e in range(n_el):
            acc -= mats_y[mi, x, e] * phi[lane, e]
        afin[x] = acc


@kernel(inline=True)
def _lane_first_switch(lane, h, shape, model, state, scratch):
    """The earliest switch in the step: a stuck element's force past its static limit, a
    slipping element's rate at rest. Returns its element (-1: none) and its fraction of
    the step."""
    n, n_el = len(shape[0]), len(shape[1])
    brows, prows, orows, elements, contacts, mbt, bmb, mass, damp = model
    q, v, a, s, phi, fresh, dq, passes = state
    qn, vs_, rhs, afree, afin, afr, e0, gaps, jac, res_c, work, phi0, stuck, small = scratch
    first = np.int64(-1)  # typed int64 from the start: no second compilation of the event
    th = 2.0
    for e in range(n_el):
        if elements[lane, e, EFRIC] == 0.0:
            continue
        the = 2.0
        if s[lane, e] == 0.0:
            if _exceeds(phi[lane, e], work[2, e]):
                the = _breakaway_fraction(phi0[e], phi[lane, e], work[2, e])
        elif s[lane, e] * work[5, e] <= 0.0:
            r0 = _dot_row(brows, e, v[lane], n)
            ra0 = _dot_row(brows, e, a[lane], n)
            the = _join_fraction(r0, ra0, work[8, e], h, s[lane, e], fresh[lane, e])
        if the < th:
            th = the
            first = e
    return first, th


@kernel(inline=True)
def _lane_switch(lane, first, th, h, mi, done, n_ev, dt, run):
    """Take the step up to its earliest switch (:func:`_vehicle_event`), add the car body
    outputs' split trapezoid its piece to the switch (the first switch of the step
    keeps the outputs' accelerations at its start), and make the matrices of the step's
    rest. Returns the fraction of the step behind, the rest's length and matrices' slot,
    and whether the switch fell at the step's end. ``run``: :func:`_vehicle_steps`' tuples."""
    shape, model, setup, mats, state, scratch, scratch2, history, blocks = run
    n, n_o = len(shape[0]), len(shape[3])
    brows, prows, orows, elements, contacts, mbt, bmb, mass, damp = model
    mats_a, mats_y, mats_w, rest, amat, sa, sb = mats
    q, v, a, s, phi, fresh, dq, passes = state
    qn, vs_, rhs, afree, afin, afr, e0, gaps, jac, res_c, work, phi0, stuck, small = scratch
    small_b, out0, out1, a2s = scratch2
    if n_ev == 0:
        for o in range(n_o):
            out0[o] = _dot_row(orows, o, a[lane], n)
            out1[o] = out0[o]
            a2s[o] = 0.0
    _vehicle_event(lane, first, th, h, model, state, scratch, small_b)
    for o in range(n_o):
        before = _dot_row(orows, o, afr, n)
        a2s[o] += 0.5 * th * (1.0 - done) * (out1[o] * out1[o] + before * before)
        out1[o] = _dot_row(orows, o, a[lane], n)
    done += th * (1.0 - done)
    if th >= 1.0 or 1.0 - done <= 1e-12:
        return done, h, mi, True  # switched at the step's end: nothing of it is left
    if th > 0.0:
        h = dt * (1.0 - done)
        _substep_matrices(
            mass[lane], damp[lane], brows, h, mats_a[rest], mats_y[rest], mats_w[rest], amat, sa, sb
        )
        mi = rest
    return done, h, mi, False


@kernel(inline=True)
def _lane_finish(lane, h, at_end, shape, model, state, scratch):
    """The step's end where no switch fell there: the trapezoid's velocities, the
    accelerations and positions; an element that broke away in the step and was held at
    rest (:func:`_join_fraction`) has its rate taken out."""
    n, n_el = len(shape[0]), len(shape[1])
    brows, prows, orows, elements, contacts, mbt, bmb, mass, damp = model
    q, v, a, s, phi, fresh, dq, passes = state
    qn, vs_, rhs, afree, afin, afr, e0, gaps, jac, res_c, work, phi0, stuck, small = scratch
    if at_end:
        return
    for x in range(n):
        v[lane, x] = _trapezoid_velocity(v[lane, x], a[lane, x], afin[x], h)
        a[lane, x] = afin[x]
        q[lane, x] = qn[x]
    for e in range(n_el):
        if fresh[lane, e] != 0.0 and s[lane, e] * work[5, e] < 0.0:
            rate = _dot_row(brows, e, v[lane], n) / bmb[lane, e, e]
            for x in range(n):
                v[lane, x] -= mbt[lane, x, e] * rate
        fresh[lane, e] = 0.0


@kernel(inline=True)
def _lane_outputs(lane, step, col, slot, done, n_ev, n_lead, run):
    """Lane ``lane``'s step into the outputs: the outputs' accelerations, the split
    trapezoid's last piece (to the step's end, in a2_out), the contact forces into the
    history's ring and the block, the compressions and stick flags; and lane 0's
    coordinates, rail deflections and friction forces where they are recorded."""
    shape, model, setup, mats, state, scratch, scratch2, history, blocks = run
    ring, hist = history[0], history[3]
    n, n_el, n_c, n_o = len(shape[0]), len(shape[1]), len(shape[2]), len(shape[3])
    c0mat, coupled, coef, direct, lin_inv = setup
    brows, prows, orows, elements, contacts, mbt, bmb, mass, damp = model
    q, v, a, s, phi, fresh, dq, passes = state
    qn, vs_, rhs, afree, afin, afr, e0, gaps, jac, res_c, work, phi0, stuck, small = scratch
    small_b, out0, out1, a2s = scratch2
    acc_out, dq_out, gap_out, stick_out, a2_out, coords_out, w_out, ff_out = blocks
    n_ring = ring.shape[1] // 2
    for o in range(n_o):
        acc_out[lane, o, col] = _dot_row(orows, o, a[lane], n)
    if n_ev > 0 and step > n_lead:
        for o in range(n_o):
            acc = acc_out[lane, o, col]
            a2s[o] += 0.5 * (1.0 - done) * (out1[o] * out1[o] + acc * acc)
            a2_out[lane, o] += a2s[o] - 0.5 * (out0[o] * out0[o] + acc * acc)
    for i in range(n_c):
        ring[i, slot, lane] = dq[lane, i]
        ring[i, slot + n_ring, lane] = dq[lane, i]
        dq_out[lane, i, col] = dq[lane, i]
        if gap_out.shape[2] > 0:
            gap_out[lane, i, col] = gaps[i] if contacts[lane, i, CHZ] != 0.0 else 0.0
    for e in range(n_el):
        stick_out[lane, e, col] = 1 if s[lane, e] == 0.0 else 0
    if coords_out.shape[1] > 0 and lane == 0:
        for x in range(n):
            coords_out[x, step] = q[0, x]
        for i in range(n_c):
            acc = hist[i, 0]
            for j in range(n_c):
                acc += c0mat[i, j] * dq[0, j]
            w_out[i, step] = acc
        for e in range(n_el):
            ff_out[e, step] = -phi[0, e]


# The vehicle step predicted across the lanes. Each step is first taken for every lane at
# once, eight lanes to a row (:func:`_vehicle_predict_rows`), in the states it starts in. A
# lane whose friction law and contacts allow it (the constant and Lenoir laws, linear
# contacts, no element broken away at the step's start) and in which no element switches
# takes that prediction as its step: it has the bits of the step taken one lane at a time
# (the same operations in the same order; the stuck elements' holds by the factors of their
# system that :func:`_solve_small` would make, :func:`_stuck_factors`). The other lanes'
# steps are taken one at a time (the loop in :func:`_vehicle_steps`). The prediction's work
# array holds everything it reads and writes, so that its rows are one array's, at offsets
# LLVM sees as distinct.

#: The blocks of the prediction's work array, in order, with their lengths in rows over n
#: coordinates, m elements and c contacts: the lanes' step matrices (A^-1, Y, W), the
#: contacts' (I + K_H C0)^-1, 1/(1 + kH c0) and kH, the elements' k, c, Fs, Fk, Lenoir slopes
#: and friction flags, the element and contact rows over the coordinates; the stuck set's
#: factors (the rows each takes, the slipping elements' weights, the multipliers, the upper
#: triangle, where each stuck element's force is found), the stick flags, the signs s,
#: whether the lane can be predicted; the state (q, v, a), the history and the profile under
#: the wheels; the prediction (q, v, a at the step's end, dQ, the friction forces, the
#: switch flag); the step's intermediates.
PREDICT_BLOCKS = (
    ("a_inv", "nn"), ("y", "nm"), ("w", "mm"), ("lin_inv", "cc"), ("inv_denom", "c"),
    ("kh", "c"), ("k", "m"), ("c", "m"), ("fs", "m"), ("fk", "m"), ("ls", "m"), ("lk", "m"),
    ("friction", "m"), ("brows", "nm"), ("prows", "cn"), ("sel", "mm"), ("g", "mm"),
    ("lower", "mm"), ("upper", "mm"), ("place", "mm"), ("stuck", "m"), ("s", "m"),
    ("ok", "1"), ("q", "n"), ("v", "n"), ("a", "n"), ("hist", "c"), ("r", "c"),
    ("q_new", "n"), ("v_new", "n"), ("a_new", "n"), ("dq", "c"), ("phi", "m"), ("flag", "1"),
    ("vs", "n"), ("e0", "c"), ("kh_e", "c"), ("defl", "m"), ("rate", "m"), ("fs_z", "m"),
    ("fk_z", "m"), ("phi_slip", "m"), ("spring", "m"), ("rhs", "n"), ("a_free", "n"),
    ("ra_free", "m"), ("hold", "m"), ("ra_end", "m"), ("rate_end", "m"),
)  # fmt: skip
(P_A, P_Y, P_W, P_LI, P_ID, P_KH, P_K, P_C, P_FS, P_FK, P_LS, P_LK, P_FR, P_BR, P_PR, P_SEL,
 P_G, P_L, P_U, P_PLACE, P_STK, P_S, P_OK, P_Q, P_V, P_AC, P_H, P_R, P_QN, P_VN, P_AN, P_DQ,
 P_PHI, P_FLAG, P_VS, P_E0, P_KE, P_D, P_RT, P_FSZ, P_FKZ, P_PS, P_SPR, P_RHS, P_AF, P_RA,
 P_HOLD, P_RAE, P_RTE) = (np.int64(k) for k in range(len(PREDICT_BLOCKS)))  # fmt: skip
# The block indices are numpy integers: numba types a global Python int as a literal, and
# compiles a function called with one once for that value (_prow 49 times per vehicle shape,
# a third of the vehicle kernel's compilation; tests/test_vehicles.py checks none is).
_PREDICT_TERMS = ("nn", "nm", "mm", "cc", "cn", "n", "m", "c", "1")


def _predict_offsets():
    """Each block's first row, then the rows in all, as coefficients of _PREDICT_TERMS."""
    first = []
    at = [0] * len(_PREDICT_TERMS)
    for _, size in PREDICT_BLOCKS + (("end", "1"),):
        first.append(tuple(at))
        at[_PREDICT_TERMS.index(size)] += 1
    return tuple(first)


#: The coefficients of :func:`_prow`: block k's first row, and (the last) the rows in all.
PREDICT_OFFSETS = _predict_offsets()


@kernel(nrt=False)
def _prow(k, n, m, nc):
    """The first row of block k of :data:`PREDICT_BLOCKS` (k = its length: the rows in all)
    for n coordinates, m elements and nc contacts. Not inlined by numba (its inlining copies
    the function's IR at each of some 80 calls): LLVM inlines it, and where k, n, m and nc
    are constants so is the row."""
    t = PREDICT_OFFSETS[k]
    return (
        t[0] * n * n + t[1] * n * m + t[2] * m * m + t[3] * nc * nc + t[4] * nc * n
        + t[5] * n + t[6] * m + t[7] * nc + t[8]
    )  # fmt: skip


def predict_rows(n, m, nc):
    """The rows of the prediction's work array for n coordinates, m elements, nc contacts."""
    return _prow.py_func(len(PREDICT_BLOCKS), n, m, nc)


@kernel(inline=True)
def _vehicle_predict_rows(wk, n, m, nc, h, coupled):
    """Every lane's step of h predicted in the states it starts in, no element switching, as
    :func:`_lane_contacts`, :func:`_lane_free` and :func:`_lane_friction` take it one lane at
    a time (the constant and Lenoir laws, linear contacts; ``coupled``: the track couples
    the wheels), eight lanes in each row operation (:mod:`frictionride._vector`): q, v, a at
    its end, the contact and friction forces, and the flag, 1 where the lane cannot be
    predicted or an element switches in the step (a stuck one's force past its static
    limit, a slipping one's rate at rest or reversed)."""
    o_a, o_y, o_w = _prow(P_A, n, m, nc), _prow(P_Y, n, m, nc), _prow(P_W, n, m, nc)
    o_li, o_id, o_kh = _prow(P_LI, n, m, nc), _prow(P_ID, n, m, nc), _prow(P_KH, n, m, nc)
    o_k, o_c = _prow(P_K, n, m, nc), _prow(P_C, n, m, nc)
    o_fs, o_fk = _prow(P_FS, n, m, nc), _prow(P_FK, n, m, nc)
    o_ls, o_lk, o_fr = _prow(P_LS, n, m, nc), _prow(P_LK, n, m, nc), _prow(P_FR, n, m, nc)
    o_br, o_pr = _prow(P_BR, n, m, nc), _prow(P_PR, n, m, nc)
    o_sel, o_g = _prow(P_SEL, n, m, nc), _prow(P_G, n, m, nc)
    o_l, o_u, o_place = _prow(P_L, n, m, nc), _prow(P_U, n, m, nc), _prow(P_PLACE, n, m, nc)
    o_stk, o_s, o_ok = _prow(P_STK, n, m, nc), _prow(P_S, n, m, nc), _prow(P_OK, n, m, nc)
    o_q, o_v, o_ac = _prow(P_Q, n, m, nc), _prow(P_V, n, m, nc), _prow(P_AC, n, m, nc)
    o_h, o_r = _prow(P_H, n, m, nc), _prow(P_R, n, m, nc)
    o_qn, o_vn, o_an = _prow(P_QN, n, m, nc), _prow(P_VN, n, m, nc), _prow(P_AN, n, m, nc)
    o_dq, o_phi, o_flag = _prow(P_DQ, n, m, nc), _prow(P_PHI, n, m, nc), _prow(P_FLAG, n, m, nc)
    o_vs, o_e0, o_ke = _prow(P_VS, n, m, nc), _prow(P_E0, n, m, nc), _prow(P_KE, n, m, nc)
    o_d, o_rt = _prow(P_D, n, m, nc), _prow(P_RT, n, m, nc)
    o_fsz, o_fkz, o_ps = _prow(P_FSZ, n, m, nc), _prow(P_FKZ, n, m, nc), _prow(P_PS, n, m, nc)
    o_spr, o_rhs, o_af = _prow(P_SPR, n, m, nc), _prow(P_RHS, n, m, nc), _prow(P_AF, n, m, nc)
    o_ra, o_hold = _prow(P_RA, n, m, nc), _prow(P_HOLD, n, m, nc)
    o_rae, o_rte = _prow(P_RAE, n, m, nc), _prow(P_RTE, n, m, nc)
    half = 0.5 * h
    # velocity Verlet's positions (_verlet_position) and the dampers' known half
    for x in range(n):
        row_verlet(wk, o_qn + x, o_q + x, o_v + x, o_ac + x, h, 0.5 * h * h)
        row_axpy(wk, o_vs + x, o_v + x, o_ac + x, half)
    # the contacts (_contact_excess's e, then linear contacts: directly, or _linear_contact)
    for i in range(nc):
        row_madd(wk, o_e0 + i, -1, o_pr + i * n, 1, o_qn, 1, n)
        row_sub2(wk, o_e0 + i, o_e0 + i, o_h + i, o_r + i)
    if coupled:
        for j in range(nc):
            row_mul(wk, o_ke + j, o_kh + j, o_e0 + j)
        for i in range(nc):
            row_madd(wk, o_dq + i, -1, o_li + i * nc, 1, o_ke, 1, nc)
    else:
        for i in range(nc):
            row_mul3(wk, o_dq + i, o_kh + i, o_e0 + i, o_id + i)
    # the elements' deflections and rates, their limits (_limits), slipping forces (_kinetic)
    for e in range(m):
        row_madd(wk, o_d + e, -1, o_br + e * n, 1, o_qn, 1, n)
        row_madd(wk, o_rt + e, -1, o_br + e * n, 1, o_vs, 1, n)
        row_limit(wk, o_fsz + e, o_fs + e, o_ls + e, o_d + e)
        row_limit(wk, o_fkz + e, o_fk + e, o_lk + e, o_d + e)
        row_mul(wk, o_ps + e, o_s + e, o_fkz + e)
        row_dot2(wk, o_spr + e, o_k + e, o_d + e, o_c + e, o_rt + e)
    # the accelerations under no friction, the elements' with them
    for x in range(n):
        row_msub(wk, o_rhs + x, -1, o_br + x, n, o_spr, 1, m)
        row_msub(wk, o_rhs + x, o_rhs + x, o_pr + x, n, o_dq, 1, nc)
    for x in range(n):
        row_madd(wk, o_af + x, -1, o_a + x * n, 1, o_rhs, 1, n)
    for e in range(m):
        row_madd(wk, o_ra + e, -1, o_br + e * n, 1, o_af, 1, n)
    # the stuck elements' holds (_hold_stuck) by their set's factors: each row's right side
    # (in the pivots' order), the multipliers, the back substitution, the forces' places
    for k in range(m):
        row_madd(wk, o_hold + k, -1, o_sel + k * m, 1, o_ra, 1, m)
        row_msub(wk, o_hold + k, o_hold + k, o_g + k * m, 1, o_ps, 1, m)
    for c in range(m):
        for r in range(c + 1, m):
            row_msub(wk, o_hold + r, o_hold + r, o_l + r * m + c, 1, o_hold + c, 1, 1)
    for c in range(m - 1, -1, -1):
        row_msub(wk, o_hold + c, o_hold + c, o_u + c * m + c + 1, 1, o_hold + c + 1, 1, m - 1 - c)
        row_div(wk, o_hold + c, o_hold + c, o_u + c * m + c)
    for e in range(m):
        row_madd(wk, o_phi + e, -1, o_place + e * m, 1, o_hold, 1, m)
        row_select(wk, o_phi + e, o_stk + e, o_phi + e, o_ps + e)
    # the elements' rates at the step's end, and the switches (_lane_first_switch)
    row_one_minus(wk, o_flag, o_ok)
    for e in range(m):
        row_msub(wk, o_rae + e, o_ra + e, o_w + e * m, 1, o_phi, 1, m)
        row_axpy(wk, o_rte + e, o_rt + e, o_rae + e, half)
        row_switch_flag(
            wk, o_flag, o_flag, o_phi + e, o_fsz + e, o_s + e, o_rte + e, o_stk + e, o_fr + e
        )
    # the accelerations and velocities at the step's end (_trapezoid_velocity)
    for x in range(n):
        row_msub(wk, o_an + x, o_af + x, o_y + x * m, 1, o_phi, 1, m)
        row_trapezoid(wk, o_vn + x, o_v + x, o_ac + x, o_an + x, half)


@kernel(nrt=False)
def _vehicle_predict(shape, wk, hist, r, step, h, coupled):
    """Every lane's step predicted at once (:func:`_vehicle_predict_rows`), the history
    hist[i, lane] and the profile r[i, step] under each wheel copied in first."""
    n, m, nc = len(shape[0]), len(shape[1]), len(shape[2])
    o_h, o_r = _prow(P_H, n, m, nc), _prow(P_R, n, m, nc)
    for lane in range(hist.shape[1]):
        for i in range(nc):
            wk[(o_h + i) * ROW_LANES + lane] = hist[i, lane]
            wk[(o_r + i) * ROW_LANES + lane] = r[i, step]
    _vehicle_predict_rows(wk, n, m, nc, h, coupled)


@kernel(nrt=False)
def _predict_follow(shape, wk, lane, state, g, able, small, order):
    """Lane ``lane``'s state into the prediction's rows, and its stuck set's factors made
    (``g``: its W), with whether its next step can be predicted: the lane can ever be
    (``able``) and no element broke away at the step's start. At the run's start, and
    after each step taken one lane at a time."""
    q, v, a, s, phi, fresh, dq, passes = state
    _predict_state(shape, wk, lane, q, v, a)
    ok = able
    for e in range(len(shape[1])):
        ok = ok and fresh[lane, e] == 0.0
    _stuck_factors(shape, wk, lane, g, s[lane], ok, small, order)


@kernel(nrt=False)
def _stuck_factors(shape, wk, lane, g, s, ok, small, order):
    """Lane ``lane``'s stuck set, factored for the prediction (``g`` = the lane's W, ``s``
    its elements' stick (0) or slip signs, ``ok`` whether it can be predicted): the pivots,
    multipliers and upper triangle that :func:`_solve_small` makes of the stuck elements'
    system (the same comparisons and operations, so that applying them gives its bits), as
    m rows, the rows past the stuck ones' the identity; each row's stuck element, the
    slipping elements' weights in it, and where each stuck element's force comes out.
    small (m, 2m) and order (2m, int) are scratch."""
    n, m, nc = len(shape[0]), len(shape[1]), len(shape[2])
    o_sel, o_g = _prow(P_SEL, n, m, nc), _prow(P_G, n, m, nc)
    o_l, o_u, o_place = _prow(P_L, n, m, nc), _prow(P_U, n, m, nc), _prow(P_PLACE, n, m, nc)
    o_stk, o_s, o_ok = _prow(P_STK, n, m, nc), _prow(P_S, n, m, nc), _prow(P_OK, n, m, nc)
    n_s = 0
    for e in range(m):
        if s[e] == 0.0:
            order[n_s] = e
            n_s += 1
        wk[(o_stk + e) * ROW_LANES + lane] = 1.0 if s[e] == 0.0 else 0.0
        wk[(o_s + e) * ROW_LANES + lane] = s[e]
    wk[o_ok * ROW_LANES + lane] = 1.0 if ok else 0.0
    # small[:, :m] the system as _solve_small eliminates it, small[:, m:] the multipliers;
    # order[m + k]: the stuck row that the pivots bring to row k
    for row in range(n_s):
        order[m + row] = row
        for cc in range(n_s):
            small[row, cc] = g[order[row], order[cc]]
            small[row, m + cc] = 0.0
    for col in range(n_s):
        piv = _pivot_row(small, col, n_s)
        if piv != col:
            _swap_rows(small, col, piv, 2 * m)
            k = order[m + col]
            order[m + col] = order[m + piv]
            order[m + piv] = k
        for row in range(col + 1, n_s):
            small[row, m + col] = _take_off(small, row, col, n_s)
    for k in range(m):
        src = order[order[m + k]] if k < n_s else -1
        for e in range(m):
            at = k * m + e
            wk[(o_sel + at) * ROW_LANES + lane] = 1.0 if e == src else 0.0
            wk[(o_g + at) * ROW_LANES + lane] = g[src, e] if k < n_s and s[e] != 0.0 else 0.0
            wk[(o_l + at) * ROW_LANES + lane] = small[k, m + e] if k < n_s and e < k else 0.0
            if k < n_s:
                wk[(o_u + at) * ROW_LANES + lane] = small[k, e] if k <= e < n_s else 0.0
            else:
                wk[(o_u + at) * ROW_LANES + lane] = 1.0 if e == k else 0.0
            wk[(o_place + at) * ROW_LANES + lane] = 0.0
    for k in range(n_s):
        wk[(o_place + order[k] * m + k) * ROW_LANES + lane] = 1.0


@kernel(nrt=False)
def _predict_setup(shape, wk, mats_a, mats_y, mats_w, lin_inv, coef, contacts, elements, model):
    """The prediction's constants, every lane's (``model``: the element, contact rows)."""
    n, m, nc = len(shape[0]), len(shape[1]), len(shape[2])
    brows, prows = model
    o_a, o_y, o_w = _prow(P_A, n, m, nc), _prow(P_Y, n, m, nc), _prow(P_W, n, m, nc)
    o_li, o_id, o_kh = _prow(P_LI, n, m, nc), _prow(P_ID, n, m, nc), _prow(P_KH, n, m, nc)
    o_el, o_br, o_pr = _prow(P_K, n, m, nc), _prow(P_BR, n, m, nc), _prow(P_PR, n, m, nc)
    fields = (EK, EC, EFS, EFK, ELS, ELK, EFRIC)  # the blocks k .. friction, in order
    for t in range(elements.shape[0]):
        for x in range(n):
            for y in range(n):
                wk[(o_a + x * n + y) * ROW_LANES + t] = mats_a[t, x, y]
            for e in range(m):
                wk[(o_y + x * m + e) * ROW_LANES + t] = mats_y[t, x, e]
        for e in range(m):
            for f in range(m):
                wk[(o_w + e * m + f) * ROW_LANES + t] = mats_w[t, e, f]
            for j in range(len(fields)):
                wk[(o_el + j * m + e) * ROW_LANES + t] = elements[t, e, fields[j]]
            for x in range(n):
                wk[(o_br + e * n + x) * ROW_LANES + t] = brows[e, x]
        for i in range(nc):
            for j in range(nc):
                wk[(o_li + i * nc + j) * ROW_LANES + t] = lin_inv[t, i, j]
            wk[(o_id + i) * ROW_LANES + t] = coef[t, i, 0]
            wk[(o_kh + i) * ROW_LANES + t] = contacts[t, i, CKH]
            for x in range(n):
                wk[(o_pr + i * n + x) * ROW_LANES + t] = prows[i, x]


@kernel(inline=True)
def _predict_state(shape, wk, lane, q, v, a):
    """Lane ``lane``'s state into the prediction's rows."""
    n, m, nc = len(shape[0]), len(shape[1]), len(shape[2])
    o_q, o_v, o_ac = _prow(P_Q, n, m, nc), _prow(P_V, n, m, nc), _prow(P_AC, n, m, nc)
    for x in range(n):
        wk[(o_q + x) * ROW_LANES + lane] = q[lane, x]
        wk[(o_v + x) * ROW_LANES + lane] = v[lane, x]
        wk[(o_ac + x) * ROW_LANES + lane] = a[lane, x]


@kernel(inline=True)
def _predict_commit(shape, wk, lane, state):
    """Lane ``lane``'s predicted step as its step: the state, the contact and friction
    forces."""
    q, v, a, dq, phi = state[0], state[1], state[2], state[6], state[4]
    n, m, nc = len(shape[0]), len(shape[1]), len(shape[2])
    o_q, o_v, o_ac = _prow(P_Q, n, m, nc), _prow(P_V, n, m, nc), _prow(P_AC, n, m, nc)
    o_qn, o_vn, o_an = _prow(P_QN, n, m, nc), _prow(P_VN, n, m, nc), _prow(P_AN, n, m, nc)
    o_dq, o_phi = _prow(P_DQ, n, m, nc), _prow(P_PHI, n, m, nc)
    for x in range(n):
        qx = wk[(o_qn + x) * ROW_LANES + lane]
        vx = wk[(o_vn + x) * ROW_LANES + lane]
        ax = wk[(o_an + x) * ROW_LANES + lane]
        q[lane, x] = wk[(o_q + x) * ROW_LANES + lane] = qx
        v[lane, x] = wk[(o_v + x) * ROW_LANES + lane] = vx
        a[lane, x] = wk[(o_ac + x) * ROW_LANES + lane] = ax
    for i in range(nc):
        dq[lane, i] = wk[(o_dq + i) * ROW_LANES + lane]
    for e in range(m):
        phi[lane, e] = wk[(o_phi + e) * ROW_LANES + lane]


def _vehicle_prediction(shape, mats, setup, elements, contacts, brows, prows, state):
    """The prediction's work array for every lane (:func:`_vehicle_predict_rows`), its
    scratch, which lanes can ever be predicted (the constant and Lenoir laws, every contact
    linear) and whether any can."""
    n, m, nc = len(shape[0]), len(shape[1]), len(shape[2])
    wk = np.zeros(predict_rows(n, m, nc) * ROW_LANES)
    _predict_setup(
        shape, wk, mats[0], mats[1], mats[2], setup[4], setup[2], contacts, elements,
        (brows, prows),
    )  # fmt: skip
    small = np.zeros((m, 2 * m))
    order = np.zeros(2 * m, dtype=np.int64)
    able = (state[7] == 1) & np.all(contacts[:, :, CHZ] == 0.0, axis=1)  # passes, contacts
    wk[_prow.py_func(P_FLAG, n, m, nc) * ROW_LANES :][:ROW_LANES] = 1.0  # none predicted yet
    for lane in range(elements.shape[0]):
        _predict_follow(shape, wk, lane, state, mats[2][lane], bool(able[lane]), small, order)
    return wk, small, order, able, bool(able.any())


@kernel(nrt=False)
def _vehicle_steps(
    shape,
    track,
    model,
    setup,
    mats,
    state,
    scratch,
    scratch2,
    history,
    stream,
    dt,
    n_lead,
    blocks,
    outs,
    pred,
):
    """The steps of :func:`run_vehicle_lanes`, after its set-up, and the run's totals: the
    arrays it made, passed in tuples (``pred``: :func:`_vehicle_prediction`'s). Compiled
    without numba's reference counting (it makes no array), so the views and the arrays
    passed to functions here cost nothing.

    Every lane's step is first predicted at once (:func:`_vehicle_predict`); a lane whose
    prediction stands takes it (:func:`_predict_commit`). The others' steps are taken one
    lane at a time, and their state then copied into the prediction's rows
    (:func:`_predict_follow`). Such a step is taken in the states it starts in first; where
    a switch falls in it
    (:func:`_lane_first_switch`), the step is taken to there (:func:`_lane_switch`) and its
    rest again from it in the new states, until a rest switches nothing (or EVENTS_CAP
    switches, counted). That loop is written here rather than in a function of its own:
    numba copies an inlined function's code once per call at a cost that grows as its
    blocks times its variables, and the loop's copy alone took 4 s of a bogie's 23 s
    compilation."""
    r = track[7]
    n_el = len(shape[1])
    phi, phi0, hist, counts_out = state[4], scratch[11], history[3], outs[6]
    n_lanes = model[3].shape[0]
    n_ring = track[0].shape[1] + 1
    n_steps = r.shape[1] - 1
    n_blk = blocks[0].shape[2]
    run = (shape, model, setup, mats, state, scratch, scratch2, history, blocks)
    wk, small, order, able, any_able = pred
    o_flag = _prow(P_FLAG, len(shape[0]), n_el, len(shape[2]))
    slot = 0
    col = 0  # step % n_blk
    for step in range(1, n_steps + 1):
        slot = slot + 1 if slot + 1 < n_ring else 0
        col = col + 1 if col + 1 < n_blk else 0
        _vehicle_history(track, history, slot)
        if any_able:
            _vehicle_predict(shape, wk, hist, r, step, dt, setup[1])
        for lane in range(n_lanes):
            done = 0.0  # the fraction of the step behind
            n_ev = 0
            if wk[o_flag * ROW_LANES + lane] == 0.0:  # predicted, and nothing switched
                _predict_commit(shape, wk, lane, state)
            else:
                for e in range(n_el):
                    phi0[e] = phi[lane, e]
                mi = lane  # the matrices of the step (or of its rest)
                h = dt
                at_end = False
                while True:
                    _lane_contacts(
                        lane, step, h, shape, model, setup, state, scratch, hist, r, counts_out
                    )
                    _lane_free(lane, h, mi, shape, model, mats, state, scratch)
                    _lane_friction(
                        lane,
                        step,
                        h,
                        mi,
                        shape,
                        model,
                        mats,
                        state,
                        scratch,
                        scratch2[0],
                        counts_out,
                    )
                    first, th = _lane_first_switch(lane, h, shape, model, state, scratch)
                    if first < 0:
                        break
                    if n_ev == EVENTS_CAP:
                        _count_unsettled(counts_out, lane, 0, step)
                        break
                    done, h, mi, at_end = _lane_switch(lane, first, th, h, mi, done, n_ev, dt, run)
                    n_ev += 1
                    if at_end:
                        break
                _lane_finish(lane, h, at_end, shape, model, state, scratch)
                if able[lane]:
                    _predict_follow(shape, wk, lane, state, mats[2][lane], able[lane], small, order)
            _lane_outputs(lane, step, col, slot, done, n_ev, n_lead, run)
        if col == n_blk - 1 or step == n_steps:
            _vehicle_sink(shape, model[4], step - col, col + 1, n_lead, blocks, stream, outs)
    _vehicle_totals(shape, n_lanes, n_steps, stream, outs)


@kernel(inline=True)
def _vehicle_totals(shape, n_lanes, n_steps, stream, outs):
    """The run's end: the filter's outputs still under way, the section's sums, losses of
    contact and stick counts into the outputs (:func:`run_vehicle_lanes`)."""
    n_el, n_c, n_o = len(shape[1]), len(shape[2]), len(shape[3])
    sums, lost, esum, gpair, pend, cur, fstate, n_full, n_section = stream
    fir, down, dec_out, sums_out, loss_out, stick_sums_out, counts_out = outs
    n_w = n_lanes * n_o
    _filter_tail(
        pend,
        cur,
        0,
        fir,
        dec_out,
        fstate[0],
        fstate[1],
        fstate[2],
        down,
        dec_out.shape[1],
        n_w,
        n_w,
        n_steps,
    )
    _stream_totals(sums, n_section - n_full, sums_out)
    for lane in range(n_lanes):
        for i in range(n_c + 1):
            for f in range(3):
                loss_out[lane, i, f] = lost[lane * (n_c + 1) + i, f]
        for e in range(n_el):
            stick_sums_out[lane, e, 0] = esum[lane * n_el + e, 0]
            stick_sums_out[lane, e, 1] = esum[lane * n_el + e, 1]
