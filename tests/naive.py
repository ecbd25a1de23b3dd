"""A slow, obvious reference implementation of the model, for the tests only.

It shares no code with the package's kernel: absolute coordinates zc, zw instead of centre
of mass and relative motion; the contact equation (15) written with the paper's two sums
over j and g_j = g(t_n - t_j), recomputed from scratch at every step (full history, O(n^2));
stick and slip switched at step boundaries only (the rules of docs/theory/oscillator.md, "Oscillator and friction", no location inside the
step). On linear cases (locked suspension, no friction) it uses the same time discretisation
as the kernel (velocity Verlet, damper trapezoidal), so the two must agree to rounding.
"""

from __future__ import annotations

import numpy as np


def _history_eq15(G, dq, n, history=None):
    """The bracket of eq. (15) without its dQ_n term:
    Sum_{j=1}^{n-1} (g_{j-1} + 2 g_j) dQ_j + Sum_{j=1}^{n} (g_j + 2 g_{j-1}) dQ_{j-1},
    g_j = G[n - j]. ``history`` keeps only the dQ_i with n - i <= history."""
    j1 = np.arange(1, n)
    first = (G[n - j1 + 1] + 2.0 * G[n - j1]) * dq[j1]
    j2 = np.arange(1, n + 1)
    second = (G[n - j2] + 2.0 * G[n - j2 + 1]) * dq[j2 - 1]
    # the j = n term of the second sum holds G[0] = 0 for dQ_n's neighbour: keep as written
    if history is not None:
        first = first[(n - j1) <= history]
        second = second[(n - (j2 - 1)) <= history]
    return first.sum() + second.sum()


def _velocities(vc, vw, ac, aw, zc_n, zw_n, dq_n, ff, p, dt):
    """Trapezoidal velocities and end accelerations of the free (slipping) bodies:
    Mc ac = Fe + Ff, Mw aw = -dQ - Fe - Ff, Fe = -ko (zc - zw) - co (vc - vw)."""
    mc, mw, ko, co = p["mc"], p["mw"], p["ko"], p["co"]
    fe_el = -ko * (zc_n - zw_n)
    # unknowns vc_n, vw_n: vc_n = vc + dt/2 (ac + (fe_el - co (vc_n - vw_n) + ff)/mc)
    a = np.array(
        [[1 + dt / 2 * co / mc, -dt / 2 * co / mc], [-dt / 2 * co / mw, 1 + dt / 2 * co / mw]]
    )
    b = np.array(
        [vc + dt / 2 * (ac + (fe_el + ff) / mc), vw + dt / 2 * (aw + (-dq_n - fe_el - ff) / mw)]
    )
    vc_n, vw_n = np.linalg.solve(a, b)
    fe = fe_el - co * (vc_n - vw_n)
    return vc_n, vw_n, (fe + ff) / mc, (-dq_n - fe - ff) / mw, fe


def run(G, dt, r, v0, *, mc, mw, ko, co, fs, fk, kh, friction, locked=False, history=None):
    """Integrate the model; returns a dict of arrays (zc, zw, vc, vw, ac, aw, ff, fe, dq, w,
    stick). ``G[j] = g(j dt)`` must have at least ``len(r) + 1`` samples unless ``history``
    is given. ``locked=True`` keeps the suspension stuck whatever the force (the limit
    Fs -> infinity)."""
    p = dict(mc=mc, mw=mw, ko=ko, co=co)
    n_steps = len(r) - 1
    big_m = mc + mw
    if history is not None:
        G = np.concatenate([G[: history + 2], np.zeros(max(0, n_steps + 2 - history - 2))])
    out = {
        k: np.zeros(n_steps + 1)
        for k in ("zc", "zw", "vc", "vw", "ac", "aw", "ff", "fe", "dq", "w", "stick")
    }
    zc = zw = r[0]
    vc = vw = v0
    ac = aw = 0.0
    stuck = (friction and fs > 0) or locked
    sdir = 0.0
    out["zc"][0] = zc
    out["zw"][0] = zw
    out["vc"][0] = vc
    out["vw"][0] = vw
    out["stick"][0] = 1.0 if stuck else 0.0
    dq = out["dq"]
    for n in range(1, n_steps + 1):
        zc_n = zc + dt * vc + 0.5 * dt * dt * ac
        zw_n = zw + dt * vw + 0.5 * dt * dt * aw
        hist = _history_eq15(G, dq, n, history)
        dq_n = kh * (zw_n - dt / 6 * hist - r[n]) / (1 + dt / 6 * kh * G[1])
        dq[n] = dq_n
        w_n = dt / 6 * (hist + G[1] * dq_n)
        if not friction and not locked:
            vc_n, vw_n, ac_n, aw_n, fe = _velocities(vc, vw, ac, aw, zc_n, zw_n, dq_n, 0.0, p, dt)
            ff = 0.0
        else:
            if not stuck:
                ff = -sdir * fk
                vc_n, vw_n, ac_n, aw_n, fe = _velocities(
                    vc, vw, ac, aw, zc_n, zw_n, dq_n, ff, p, dt
                )
                if np.sign(vc_n - vw_n) != sdir:
                    # v_rel changed sign within the step: join with the common velocity
                    v = (mc * vc_n + mw * vw_n) / big_m
                    vc_n = vw_n = v
                    stuck = True
            else:
                a_n = -dq_n / big_m
                vc_n = vc + 0.5 * dt * (ac + a_n)
                vw_n = vw + 0.5 * dt * (aw + a_n)
            if stuck:
                fe = -ko * (zc_n - zw_n)
                f_req = -fe - mc * dq_n / big_m
                if locked or abs(f_req) <= fs:
                    ff = f_req
                    ac_n = aw_n = -dq_n / big_m
                else:
                    stuck = False
                    sdir = -np.sign(f_req)
                    ff = fk * np.sign(f_req)
                    ac_n = (fe + ff) / mc
                    aw_n = (-dq_n - fe - ff) / mw
        zc, zw, vc, vw, ac, aw = zc_n, zw_n, vc_n, vw_n, ac_n, aw_n
        for k, v in (
            ("zc", zc),
            ("zw", zw),
            ("vc", vc),
            ("vw", vw),
            ("ac", ac),
            ("aw", aw),
            ("ff", ff),
            ("fe", fe),
            ("w", w_n),
        ):
            out[k][n] = v
        out["stick"][n] = 1.0 if stuck else 0.0
    return out


def _sign(x):
    """np.sign of a Python float, without the numpy scalar round trip (run_rigid's loop)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def run_rigid(dt, r, v0, *, mc, mw, ko, co, fs, fk, kh, friction):
    """:func:`run` on a rail that does not deflect (w = 0, so no history sum), written with
    Python floats so that a run of 10^5 steps takes about a second: the same rules
    (velocity Verlet, damper trapezoidal, stick and slip switched at step boundaries only)
    and the same dict of arrays. For the order-of-convergence tests, which need small
    steps."""
    r = [float(x) for x in r]
    n_steps = len(r) - 1
    big_m = mc + mw
    zc = zw = r[0]
    vc = vw = float(v0)
    ac = aw = 0.0
    ff = fe = dq_n = 0.0
    stuck = bool(friction and fs > 0)
    sdir = 0.0
    rows = [(zc, zw, vc, vw, ac, aw, ff, fe, dq_n, 0.0, 1.0 if stuck else 0.0)]
    # the trapezoidal velocities of the free bodies solve
    # [[1 + h co/mc, -h co/mc], [-h co/mw, 1 + h co/mw]] (vc_n, vw_n) = (bc, bw), h = dt/2
    h = 0.5 * dt
    a11, a12, a21, a22 = 1 + h * co / mc, -h * co / mc, -h * co / mw, 1 + h * co / mw
    det = a11 * a22 - a12 * a21
    for n in range(1, n_steps + 1):
        zc_n = zc + dt * vc + 0.5 * dt * dt * ac
        zw_n = zw + dt * vw + 0.5 * dt * dt * aw
        dq_n = kh * (zw_n - r[n])
        fe_el = -ko * (zc_n - zw_n)
        if stuck:
            a_n = -dq_n / big_m
            vc_n = vc + h * (ac + a_n)
            vw_n = vw + h * (aw + a_n)
        else:
            ff = -sdir * fk if friction else 0.0
            bc = vc + h * (ac + (fe_el + ff) / mc)
            bw = vw + h * (aw + (-dq_n - fe_el - ff) / mw)
            vc_n = (bc * a22 - a12 * bw) / det
            vw_n = (a11 * bw - a21 * bc) / det
            fe = fe_el - co * (vc_n - vw_n)
            ac_n = (fe + ff) / mc
            aw_n = (-dq_n - fe - ff) / mw
            if friction and _sign(vc_n - vw_n) != sdir:
                # v_rel changed sign within the step: join at the step's end
                vc_n = vw_n = (mc * vc_n + mw * vw_n) / big_m
                stuck = True
        if stuck:
            fe = fe_el
            f_req = -fe - mc * dq_n / big_m
            if abs(f_req) <= fs:
                ff = f_req
                ac_n = aw_n = -dq_n / big_m
            else:
                # breakaway at the step's end
                stuck = False
                sdir = -_sign(f_req)
                ff = fk * _sign(f_req)
                ac_n = (fe + ff) / mc
                aw_n = (-dq_n - fe - ff) / mw
        zc, zw, vc, vw, ac, aw = zc_n, zw_n, vc_n, vw_n, ac_n, aw_n
        rows.append((zc, zw, vc, vw, ac, aw, ff, fe, dq_n, 0.0, 1.0 if stuck else 0.0))
    cols = np.array(rows).T
    names = ("zc", "zw", "vc", "vw", "ac", "aw", "ff", "fe", "dq", "w", "stick")
    return dict(zip(names, cols))


# ------------------------------------------------------------------------------------------
# The friction and contact laws beyond the paper's (vehicle.friction_law, contact.law), in the
# same independent style: absolute coordinates, the paper's eq. (15) summed from scratch,
# stick and slip switched at step boundaries only; each implicit equation solved by
# scipy.optimize.brentq on its residual (nothing of the kernel's Newton iterations).


def _brentq(f, lo, hi):
    """The root of an increasing f on [lo, hi], widening the bracket until it holds one."""
    from scipy.optimize import brentq

    width = max(hi - lo, 1e-300)
    while f(lo) > 0.0:
        lo -= width
        width *= 2.0
    width = max(hi - lo, 1e-300)
    while f(hi) < 0.0:
        hi += width
        width *= 2.0
    return brentq(f, lo, hi, xtol=1e-300, rtol=8.9e-16, maxiter=500)


def _history_window(G, dq, n, history):
    """:func:`_history_eq15`, the same two sums of eq. (15) written over the lags
    m = n - j they keep (m <= ``history``, or every lag), so that a step costs the history's
    length rather than the run's: Sum_{m=1}^{n-1} (g_{m+1} + 2 g_m) dQ_{n-m} +
    Sum_{m=1}^{n} (g_{m-1} + 2 g_m) dQ_{n-m}, g_m = G[m]."""
    top = n if history is None else min(n, history)
    m1 = np.arange(1, min(n - 1, top) + 1)
    m2 = np.arange(1, top + 1)
    return ((G[m1 + 1] + 2.0 * G[m1]) * dq[n - m1]).sum() + (
        (G[m2 - 1] + 2.0 * G[m2]) * dq[n - m2]
    ).sum()


def _contact_force(e, c0, kh, hertz, q0):
    """dQ_n from the contact equation with the wheel's compression e - c0 dQ_n beyond the
    static one (e = zw_n - (the known part of w_n) - r_n, c0 dQ_n the rest of w_n):
    linear, dQ = kH (e - c0 dQ); Hertz, Q0 + dQ = C_H (d0 + e - c0 dQ)^(3/2) where the
    compression is positive and 0 where it is not (the wheel off the rail), with the
    stiffness 3/2 Q0/d0 at the static load equal to kH: d0 = 3/2 Q0/kH, C_H = Q0/d0^(3/2).
    Returns (dQ, total compression)."""
    if not hertz:
        return kh * e / (1.0 + kh * c0), 0.0
    d0 = 1.5 * q0 / kh
    ch = q0 / d0**1.5
    if c0 == 0.0:  # a rigid rail: the force follows from the compression alone
        return (ch * (d0 + e) ** 1.5 - q0 if d0 + e > 0.0 else -q0), d0 + e

    def residual(dq):  # increasing in dq: the force grows, the compression shrinks
        compression = d0 + e - c0 * dq
        return q0 + dq - (ch * compression**1.5 if compression > 0.0 else 0.0)

    if residual(-q0) >= 0.0:  # no compression even without any force: free flight
        return -q0, d0 + e + c0 * q0
    dq = _brentq(residual, -q0, ch * max(d0 + e + c0 * q0, 0.0) ** 1.5)
    return dq, d0 + e - c0 * dq


def run_laws(
    G,
    dt,
    r,
    v0,
    *,
    mc,
    mw,
    ko,
    co,
    fs,
    fk,
    kh,
    friction,
    locked=False,
    history=None,
    law="constant",
    kappa=0.0,
    normal_n=None,
    vs=None,
    dex=None,
    contact="linear",
    q0=None,
    zr0=0.0,
    start_slip=0.0,
):
    """:func:`run` with the other friction and contact laws; the same dict of arrays, and
    ``gap`` (the total compression under Hertzian contact).

    ``G`` None is a rigid rail (w = 0). fs, fk: the friction limits at the static normal
    force ``normal_n`` (N). ``law``:

    - "constant": fs and fk;
    - "lenoir": the normal force N = max(0, normal_n + kappa ko (zc - zw)) scales both
      limits, Fs = fs N / normal_n, Fk = fk N / normal_n;
    - "stribeck": the kinetic force F(v) = fk + (fs - fk) exp(-(|v| / vs)^dex) at the
      relative speed |v| at the end of the slip step (the trapezoid implicit in v_rel:
      brentq), F(0) = fs at a breakaway.

    ``contact``: "linear" or "hertz" (:func:`_contact_force`, static load ``q0``).
    ``zr0`` starts the car body zr0 above the wheel (zc - zw = zr0) with the wheel on the
    profile unloaded; ``start_slip`` (+-1) starts it slipping in that direction from rest,
    with the accelerations of the slip at t = 0 (else it starts stuck where Fs > 0, as
    :func:`run` does)."""
    hertz = contact == "hertz"
    n_steps = len(r) - 1
    big_m = mc + mw
    rigid = G is None
    if not rigid and history is not None:
        G = np.concatenate([G[: history + 2], np.zeros(max(0, n_steps + 2 - history - 2))])

    def limits(zr):
        if law != "lenoir":
            return fs, fk
        scale = max(0.0, normal_n + kappa * ko * zr) / normal_n
        return fs * scale, fk * scale

    def kinetic(fs_z, fk_z, speed):
        if law != "stribeck":
            return fk_z
        return fk_z + (fs_z - fk_z) * np.exp(-((speed / vs) ** dex))

    # the trapezoidal velocities of the free bodies solve
    # [[1 + h co/mc, -h co/mc], [-h co/mw, 1 + h co/mw]] (vc_n, vw_n) = (bc, bw), h = dt/2
    h = 0.5 * dt
    a11, a12, a21, a22 = 1 + h * co / mc, -h * co / mc, -h * co / mw, 1 + h * co / mw
    det = a11 * a22 - a12 * a21

    def free_velocities(vc, vw, ac, aw, zc_n, zw_n, dq_n, ff):
        """Trapezoidal velocities and end accelerations of the two free bodies with a
        friction force ff (:func:`_velocities`, the 2 x 2 system by Cramer's rule)."""
        fe_el = -ko * (zc_n - zw_n)
        bc = vc + h * (ac + (fe_el + ff) / mc)
        bw = vw + h * (aw + (-dq_n - fe_el - ff) / mw)
        vc_n = (bc * a22 - a12 * bw) / det
        vw_n = (a11 * bw - a21 * bc) / det
        fe = fe_el - co * (vc_n - vw_n)
        return vc_n, vw_n, (fe + ff) / mc, (-dq_n - fe - ff) / mw, fe

    out = {
        k: np.zeros(n_steps + 1)
        for k in ("zc", "zw", "vc", "vw", "ac", "aw", "ff", "fe", "dq", "w", "stick", "gap")
    }
    zc, zw = r[0] + zr0, r[0]
    vc = vw = v0
    ac = aw = 0.0
    stuck = (friction and limits(zr0)[0] > 0) or locked
    sdir = 0.0
    ff = 0.0
    if start_slip:
        stuck = False
        sdir = float(start_slip)
        fs_z, fk_z = limits(zr0)
        ff = -sdir * kinetic(fs_z, fk_z, 0.0)
        ac = (-ko * zr0 + ff) / mc
        aw = (ko * zr0 - ff) / mw
    out["zc"][0], out["zw"][0], out["vc"][0], out["vw"][0] = zc, zw, vc, vw
    out["ac"][0], out["aw"][0], out["ff"][0] = ac, aw, ff
    out["stick"][0] = 1.0 if stuck else 0.0
    out["gap"][0] = 1.5 * q0 / kh if hertz else 0.0
    dq = out["dq"]
    for n in range(1, n_steps + 1):
        zc_n = zc + dt * vc + 0.5 * dt * dt * ac
        zw_n = zw + dt * vw + 0.5 * dt * dt * aw
        if rigid:
            hist, c0 = 0.0, 0.0
        else:
            hist = dt / 6 * _history_window(G, dq, n, history)
            c0 = dt / 6 * G[1]
        dq_n, gap = _contact_force(zw_n - hist - r[n], c0, kh, hertz, q0)
        dq[n] = dq_n
        w_n = hist + c0 * dq_n
        fs_z, fk_z = limits(zc_n - zw_n)
        if not friction and not locked:
            vc_n, vw_n, ac_n, aw_n, fe = free_velocities(vc, vw, ac, aw, zc_n, zw_n, dq_n, 0.0)
            ff = 0.0
        else:
            if not stuck:
                if law == "stribeck" and fs_z > fk_z:
                    # the trapezoid's v_rel is linear in the friction force: from its values
                    # at F = fs and F = fk, the F(|v_rel|) that reproduces v_rel
                    ends = [
                        free_velocities(vc, vw, ac, aw, zc_n, zw_n, dq_n, -sdir * f)
                        for f in (fs_z, fk_z)
                    ]
                    v_s, v_k = (e[0] - e[1] for e in ends)

                    def mismatch(v):  # increasing while dt meets the Stribeck limit
                        share = (kinetic(fs_z, fk_z, abs(v)) - fk_z) / (fs_z - fk_z)
                        return v - (v_k + share * (v_s - v_k))

                    v_rel = _brentq(mismatch, min(v_s, v_k), max(v_s, v_k))
                    ff = -sdir * kinetic(fs_z, fk_z, abs(v_rel))
                else:
                    ff = -sdir * fk_z
                vc_n, vw_n, ac_n, aw_n, fe = free_velocities(vc, vw, ac, aw, zc_n, zw_n, dq_n, ff)
                if np.sign(vc_n - vw_n) != sdir:
                    # v_rel changed sign within the step: join with the common velocity
                    v = (mc * vc_n + mw * vw_n) / big_m
                    vc_n = vw_n = v
                    stuck = True
            else:
                a_n = -dq_n / big_m
                vc_n = vc + 0.5 * dt * (ac + a_n)
                vw_n = vw + 0.5 * dt * (aw + a_n)
            if stuck:
                fe = -ko * (zc_n - zw_n)
                f_req = -fe - mc * dq_n / big_m
                if locked or abs(f_req) <= fs_z:
                    ff = f_req
                    ac_n = aw_n = -dq_n / big_m
                else:
                    # breakaway at the step's end, from rest: the kinetic force at speed 0
                    stuck = False
                    sdir = -np.sign(f_req)
                    ff = kinetic(fs_z, fk_z, 0.0) * np.sign(f_req)
                    ac_n = (fe + ff) / mc
                    aw_n = (-dq_n - fe - ff) / mw
        zc, zw, vc, vw, ac, aw = zc_n, zw_n, vc_n, vw_n, ac_n, aw_n
        for k, v in (
            ("zc", zc),
            ("zw", zw),
            ("vc", vc),
            ("vw", vw),
            ("ac", ac),
            ("aw", aw),
            ("ff", ff),
            ("fe", fe),
            ("w", w_n),
            ("gap", gap),
        ):
            out[k][n] = v
        out["stick"][n] = 1.0 if stuck else 0.0
    return out


# ------------------------------------------------------------------------------------------
# Steady deflection of the damped beam on its foundation at a distance from a moving load:
# the integral over s of a cross Green's function (tests/test_cross_green.py).


def steady_deflection_at_m_per_n(xi_m, EI, m, k, c, V):
    """Deflection at xi = x - V t (m; ahead of the load positive) under a constant unit load
    moving at V in +x along the infinite beam (EI w'''' + m w_tt + c w_t + k w = delta(x - V t)),
    in m/N, in closed form by residues.

    In the load's frame w(x, t) = w(xi): w_t = -V w', w_tt = V^2 w'', so
    EI w'''' + m V^2 w'' - c V w' + k w = delta(xi) and, with w = (1/2 pi) Int W(b) e^(i b xi) db,
    W = 1/P(b), P(b) = EI b^4 - m V^2 b^2 - i c V b + k (the sign of the damping term is that
    of e^(+i b xi); with e^(-i b xi) it would be +i c V b). P has no real root for V > 0 (its
    imaginary part vanishes only at b = 0, where P = k), so for xi > 0 the contour closes in
    the upper half plane, w = i Sum_{Im r > 0} e^(i r xi)/P'(r), and for xi < 0 in the lower,
    w = -i Sum_{Im r < 0} e^(i r xi)/P'(r); both agree at xi = 0 (1/P falls as b^-4). The roots
    of the quartic come from numpy.roots, polished by two Newton steps."""
    xi = float(xi_m)
    coef = np.array([EI, 0.0, -m * V * V, -1j * c * V, k], dtype=complex)
    dcoef = np.array([4.0 * EI, 0.0, -2.0 * m * V * V, -1j * c * V], dtype=complex)
    roots = np.roots(coef)
    for _ in range(2):
        roots = roots - np.polyval(coef, roots) / np.polyval(dcoef, roots)
    if xi >= 0.0:
        sel = roots[roots.imag > 0.0]
        total = 1j * np.sum(np.exp(1j * sel * xi) / np.polyval(dcoef, sel))
    else:
        sel = roots[roots.imag < 0.0]
        total = -1j * np.sum(np.exp(1j * sel * xi) / np.polyval(dcoef, sel))
    if sel.size != 2:
        raise ValueError(f"expected two roots on each side of the real axis, got {roots}")
    return float(total.real)


def steady_deflection_at_quad_m_per_n(xi_m, EI, m, k, c, V):
    """:func:`steady_deflection_at_m_per_n` by numerical quadrature instead, as a cross-check:
    P(-b) = conj(P(b)) on the real axis, so w(xi) = (1/pi) Int_0^inf Re(e^(i b xi)/P(b)) db =
    (1/pi) Int_0^inf (D cos(b xi) - c V b sin(b xi)) / (D^2 + (c V b)^2) db,
    D = EI b^4 - m V^2 b^2 + k; quad on [0, B] split at multiples of lambda = (k/4EI)^(1/4),
    QAWF (scipy's Fourier-integral rule) beyond B for xi != 0."""
    from scipy.integrate import quad

    xi = float(xi_m)
    lam = (k / (4.0 * EI)) ** 0.25

    def f(b):
        d = EI * b**4 - m * V * V * b * b + k
        return (d * np.cos(b * xi) - c * V * b * np.sin(b * xi)) / (d * d + (c * V * b) ** 2)

    pts = [
        0.0,
        0.25 * lam,
        0.5 * lam,
        0.75 * lam,
        lam,
        1.5 * lam,
        2.0 * lam,
        3.0 * lam,
        4.0 * lam,
        8.0 * lam,
        16.0 * lam,
    ]
    opts = dict(epsabs=1e-14 / k, epsrel=1e-12, limit=500)
    total = sum(quad(f, lo, hi, **opts)[0] for lo, hi in zip(pts[:-1], pts[1:]))
    big = pts[-1]
    if xi == 0.0:

        def g(b):
            d = EI * b**4 - m * V * V * b * b + k
            return d / (d * d + (c * V * b) ** 2)

        total += quad(g, big, np.inf, **opts)[0]
    else:

        def amp_cos(b):
            d = EI * b**4 - m * V * V * b * b + k
            return d / (d * d + (c * V * b) ** 2)

        def amp_sin(b):
            d = EI * b**4 - m * V * V * b * b + k
            return -c * V * b / (d * d + (c * V * b) ** 2)

        w = abs(xi)
        sgn = 1.0 if xi > 0 else -1.0
        fourier = dict(epsabs=opts["epsabs"], limlst=200, limit=500)
        total += quad(amp_cos, big, np.inf, weight="cos", wvar=w, **fourier)[0]
        total += sgn * quad(amp_sin, big, np.inf, weight="sin", wvar=w, **fourier)[0]
    return float(total / np.pi)
