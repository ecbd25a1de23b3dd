"""A slow, obvious stick-slip reference for the vehicles with several friction elements.

Nothing here comes from the package. A vehicle of tests/naive_vehicle.py (mass matrix M,
suspension rows B with their k and c, wheel rows P) on a rigid track, each wheel in linear
contact, dQ = kH (P q - r(t)), each suspension element with a Coulomb friction element
(static limit Fs, kinetic Fk), integrated by scipy's DOP853 between events that scipy
locates:

    M q'' = -B^T (k B q + c B q') - P^T dQ - B^T phi

with phi_e = s_e Fk for a slipping element (s_e the sign of its rate B_e q') and, for the
stuck set S, the forces that hold B_S q'' = 0. A stuck element slips where |phi_e| reaches
Fs, in the direction of phi_e; a slipping one sticks where its rate reaches zero, unless the
force that would hold it passes Fs (then it slips the other way). A join keeps the momentum:
the rates of the stuck set are taken out by the M^-1-weighted projection. The model's
physics, written again without the kernel's step.

The other laws, each optional:
- Lenoir: the limits grow with the element's deflection z_e = B_e q, Fs + ls z_e and
  Fk + lk z_e, never below zero (the link's normal force follows the spring);
- Stribeck: a slipping element's force falls from Fs at rest towards Fk as its speed u
  grows, Fk + (Fs - Fk) exp(-(u / vs)^n);
- Hertz: a wheel's total force is C_H delta^(3/2) of its total compression delta = delta0 +
  P_i q - r_i (none in flight, delta <= 0), C_H delta0^(3/2) = Q0 its static load and
  (3/2) C_H delta0^(1/2) = kH its stiffness there; dQ = C_H delta^(3/2) - Q0.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


class StickSlipVehicle:
    """The equations of motion of ``lv`` (a :class:`naive_vehicle.LinearVehicle`) with
    friction limits ``fs``, ``fk`` (N) at every element and contact stiffness ``kh``
    (N/m), over the profile ``profile(t)`` (m, one value per wheel)."""

    def __init__(self, lv, kh, fs, fk, profile, lenoir=(0.0, 0.0), stribeck=None, hertz_q0=None):
        self.lv, self.kh, self.fs, self.fk, self.profile = lv, kh, fs, fk, profile
        self.m_inv = np.linalg.inv(lv.mass)
        self.n = lv.mass.shape[0]
        self.lenoir, self.stribeck = lenoir, stribeck
        self.q0 = None if hertz_q0 is None else np.asarray(hertz_q0, dtype=float)
        if self.q0 is not None:
            self.delta0 = 1.5 * self.q0 / kh
            self.ch = self.q0 / self.delta0**1.5

    def limits(self, q):
        """Every element's static and kinetic limits at the coordinates q."""
        z = self.lv.brows @ q
        ls, lk = self.lenoir
        return np.maximum(0.0, self.fs + ls * z), np.maximum(0.0, self.fk + lk * z)

    def kinetic(self, q, v):
        """Every element's kinetic force at its speed, were it slipping."""
        fs, fk = self.limits(q)
        if self.stribeck is None:
            return fk
        vs, n = self.stribeck
        speed = np.abs(self.lv.brows @ v)
        return fk + (fs - fk) * np.exp(-((speed / vs) ** n))

    def contact(self, t, q):
        """Every wheel's dQ."""
        d = self.lv.prows @ q - self.profile(t)
        if self.q0 is None:
            return self.kh * d
        delta = np.maximum(self.delta0 + d, 0.0)
        return self.ch * delta**1.5 - self.q0

    def contact_series(self, t_grid, q_grid):
        """Every wheel's dQ at the times ``t_grid`` from the coordinates there."""
        return np.array([self.contact(t, q) for t, q in zip(t_grid, q_grid.T)]).T

    def free_acceleration(self, t, q, v):
        """q'' without friction."""
        lv = self.lv
        d, dd = lv.brows @ q, lv.brows @ v
        dq = self.contact(t, q)
        force = -lv.brows.T @ (lv.k * d + lv.c * dd) - lv.prows.T @ dq
        return self.m_inv @ force

    def forces(self, t, q, v, s):
        """Every element's friction force in the states s (0 stuck, +-1 slipping)."""
        b = self.lv.brows
        a0 = self.free_acceleration(t, q, v)
        phi = np.where(s != 0, s * self.kinetic(q, v), 0.0)
        stuck = np.flatnonzero(s == 0)
        if stuck.size:
            g = b @ self.m_inv @ b.T
            rhs = b[stuck] @ a0 - g[np.ix_(stuck, np.flatnonzero(s != 0))] @ phi[s != 0]
            phi[stuck] = np.linalg.solve(g[np.ix_(stuck, stuck)], rhs)
        return phi

    def acceleration(self, t, q, v, s):
        phi = self.forces(t, q, v, s)
        return self.free_acceleration(t, q, v) - self.m_inv @ self.lv.brows.T @ phi

    def run(self, t_grid, rtol=1e-11, atol=1e-14):
        """Integrate from rest, every element stuck, over ``t_grid``: the coordinates and
        the stick flags at its times, and the number of switches."""
        n, b = self.n, self.lv.brows
        n_el = b.shape[0]
        s = np.zeros(n_el)
        y = np.zeros(2 * n)
        t0, t_end = t_grid[0], t_grid[-1]
        q_out = np.empty((n, t_grid.size))
        stick_out = np.empty((n_el, t_grid.size), dtype=bool)
        switches = 0

        def rhs(t, y):
            q, v = y[:n], y[n:]
            return np.concatenate([v, self.acceleration(t, q, v, s)])

        while t0 < t_end:
            events = []
            for e in range(n_el):
                if s[e] == 0:
                    for sign in (1.0, -1.0):

                        def breaks(t, y, e=e, sign=sign):
                            phi = self.forces(t, y[:n], y[n:], s)
                            return sign * phi[e] - self.limits(y[:n])[0][e]

                        breaks.terminal, breaks.direction = True, 1.0
                        events.append(breaks)
                else:

                    def stops(t, y, e=e):
                        return b[e] @ y[n:]

                    stops.terminal, stops.direction = True, -s[e]
                    events.append(stops)
            sol = solve_ivp(
                rhs,
                (t0, t_end),
                y,
                method="DOP853",
                rtol=rtol,
                atol=atol,
                events=events,
                dense_output=True,
            )
            t1 = sol.t[-1]
            inside = (t_grid >= t0) & (t_grid <= t1)
            if inside.any():
                ys = sol.sol(t_grid[inside])
                q_out[:, inside] = ys[:n]
                stick_out[:, inside] = (s == 0)[:, None]
            y = sol.y[:, -1].copy()
            if sol.status != 1:
                break
            # the earliest event: which element switches
            hit = [k for k, te in enumerate(sol.t_events) if te.size]
            k = hit[0]
            e = [ee for ee in range(n_el) for _ in ((0, 1) if s[ee] == 0 else (0,))][k]
            q, v = y[:n], y[n:]
            if s[e] == 0:
                s[e] = 1.0 if self.forces(t1, q, v, s)[e] > 0 else -1.0
            else:
                s[e] = 0.0
                phi = self.forces(t1, q, v, s)
                if abs(phi[e]) > self.limits(q)[0][e]:
                    s[e] = 1.0 if phi[e] > 0 else -1.0
                else:
                    stuck = np.flatnonzero(s == 0)
                    bs = b[stuck]
                    lam = np.linalg.solve(bs @ self.m_inv @ bs.T, bs @ v)
                    y[n:] = v - self.m_inv @ bs.T @ lam
            switches += 1
            t0 = t1
        return q_out, stick_out, switches
