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
the rates of the stuck set are taken out by the M^-1-weighted projection. A switch moves
the holding forces of the other stuck elements (a join's hold replaces a kinetic force, a
break-away's kinetic force a hold): any of them it leaves past its static limit breaks away
at the same instant, the largest excess first, until every hold is within its limit (scipy's
events see only a crossing, never a function already past zero where an integration
starts). scipy sees an event only where its function has changed sign between the ends of
one of its steps, so a holding force that passes its limit and falls back within a step, or
a rate that passes zero and turns back, would go unseen: every integration between events
is scanned on its dense output every ``scan_s`` and the earliest crossing is taken, located
by brentq (at 10 us, an excursion the scan steps over peaks at most its curvature times
scan_s^2 / 8 past zero: 7 mN for the holding force that passes its limit by 0.5 N for 50 us
on the Lenoir bogie). The model's physics, written again without
the kernel's step.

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
from scipy.optimize import brentq


class StickSlipVehicle:
    """The equations of motion of ``lv`` (a :class:`naive_vehicle.LinearVehicle`) with
    friction limits ``fs``, ``fk`` (N) at every element and contact stiffness ``kh``
    (N/m), over the profile ``profile(t)`` (m, one value per wheel; t a time or an array of
    them). Every state function takes one state (q, v of shape (n,)) or many side by side
    (shape (n, m), with t of shape (m,))."""

    def __init__(
        self,
        lv,
        kh,
        fs,
        fk,
        profile,
        lenoir=(0.0, 0.0),
        stribeck=None,
        hertz_q0=None,
        scan_s=1e-5,
    ):
        self.lv, self.kh, self.fs, self.fk, self.profile = lv, kh, fs, fk, profile
        self.m_inv = np.linalg.inv(lv.mass)
        self.n = lv.mass.shape[0]
        self.g = lv.brows @ self.m_inv @ lv.brows.T
        self._set_cache = {}
        self._last_switch = (None, None)
        self.lenoir, self.stribeck, self.scan_s = lenoir, stribeck, scan_s
        self.q0 = None if hertz_q0 is None else np.asarray(hertz_q0, dtype=float)
        if self.q0 is not None:
            self.delta0 = 1.5 * self.q0 / kh
            self.ch = self.q0 / self.delta0**1.5

    @staticmethod
    def _col(a, x):
        """a (one value per row of x) as a column that broadcasts against x, x of one
        state or many."""
        return a[:, None] if x.ndim == 2 else a

    def limits(self, q):
        """Every element's static and kinetic limits at the coordinates q."""
        ls, lk = self.lenoir
        if ls == 0.0 and lk == 0.0:  # Coulomb's constant limits (fs, fk > 0)
            shape = (self.lv.brows.shape[0], *q.shape[1:])
            return np.full(shape, self.fs), np.full(shape, self.fk)
        z = self.lv.brows @ q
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
        delta = np.maximum(self._col(self.delta0, d) + d, 0.0)
        return self._col(self.ch, d) * delta**1.5 - self._col(self.q0, d)

    def free_acceleration(self, t, q, v):
        """q'' without friction."""
        lv = self.lv
        d, dd = lv.brows @ q, lv.brows @ v
        dq = self.contact(t, q)
        force = -lv.brows.T @ (self._col(lv.k, d) * d + self._col(lv.c, dd) * dd) - lv.prows.T @ dq
        return self.m_inv @ force

    def forces(self, t, q, v, s, a0=None):
        """Every element's friction force in the states s (0 stuck, +-1 slipping); a0 the
        acceleration without friction, where known."""
        b = self.lv.brows
        if a0 is None:
            a0 = self.free_acceleration(t, q, v)
        slipping, stuck, _, g_slip, held_inverse = self._sets(s)
        phi = np.zeros_like(b @ q)
        phi[slipping] = self._col(s[slipping], phi) * self.kinetic(q, v)[slipping]
        if stuck.size:
            rhs = b[stuck] @ a0 - g_slip @ phi[slipping]
            phi[stuck] = held_inverse @ rhs
        return phi

    def _sets(self, s):
        """The slipping and the stuck elements of the states s, and the blocks of B M^-1 B^T
        that hold the stuck ones, and the held block's inverse (kept for each set met)."""
        key = s.tobytes()
        if key not in self._set_cache:
            slipping, stuck = np.flatnonzero(s != 0), np.flatnonzero(s == 0)
            held = self.g[np.ix_(stuck, stuck)]
            inverse = np.linalg.inv(held) if stuck.size else held
            self._set_cache[key] = (slipping, stuck, held, self.g[np.ix_(stuck, slipping)], inverse)
        return self._set_cache[key]

    def acceleration(self, t, q, v, s):
        a0 = self.free_acceleration(t, q, v)
        return a0 - self.m_inv @ self.lv.brows.T @ self.forces(t, q, v, s, a0)

    def switch_values(self, t, y, s):
        """Every element's switch function in the states s at y = (q, v): a stuck
        element's |phi| - Fs, a slipping one's rate against its slip, -s B v; each passes
        zero upwards where its element switches."""
        q, v = y[: self.n], y[self.n :]
        phi = self.forces(t, q, v, s)
        held = self._col(s == 0, phi)
        return np.where(
            held, np.abs(phi) - self.limits(q)[0], -self._col(s, phi) * (self.lv.brows @ v)
        )

    def _switch_once(self, t, y, s):
        """switch_values at (t, y), once for all the elements' event functions, which scipy
        calls one after another at the same point."""
        key = (t, y.tobytes(), s.tobytes())
        if self._last_switch[0] != key:
            self._last_switch = (key, self.switch_values(t, y, s))
        return self._last_switch[1]

    def _earliest(self, sol, t0, t1, s):
        """The earliest switch in (t0, t1] that a scan of the dense output every scan_s
        finds, located by brentq: (time, element), or None."""
        ts = np.linspace(t0, t1, max(2, int(np.ceil((t1 - t0) / self.scan_s)) + 1))
        values = self.switch_values(ts, sol(ts), s)
        crossed = (values[:, 1:] > 0.0) & (values[:, :-1] <= 0.0)
        if not crossed.any():
            return None
        k = int(np.argmax(crossed.any(axis=0)))
        found = []
        for e in np.flatnonzero(crossed[:, k]):

            def value(tt, e=e):
                return self.switch_values(tt, sol(tt), s)[e]

            found.append((brentq(value, ts[k], ts[k + 1], xtol=1e-14, rtol=1e-15), int(e)))
        return min(found)

    def _cascade(self, t, y, s):
        """After a switch at t: every stuck element whose hold the switch left past its
        static limit breaks away (in s), the largest excess first; the number broken."""
        broken = 0
        while True:
            excess = np.where(s == 0, self.switch_values(t, y, s), -np.inf)
            e = int(np.argmax(excess))
            if excess[e] <= 0.0:
                return broken
            s[e] = 1.0 if self.forces(t, y[: self.n], y[self.n :], s)[e] > 0 else -1.0
            broken += 1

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

                def switch(t, y, e=e):
                    return self._switch_once(t, y, s)[e]

                switch.terminal, switch.direction = True, 1.0
                events.append(switch)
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
            t1, first = sol.t[-1], None
            if sol.status == 1:
                first = next(k for k, te in enumerate(sol.t_events) if te.size)
            scanned = self._earliest(sol.sol, t0, t1, s)
            if scanned is not None and (first is None or scanned[0] < t1):
                t1, first = scanned
            inside = (t_grid >= t0) & (t_grid <= t1)
            if inside.any():
                ys = sol.sol(t_grid[inside])
                q_out[:, inside] = ys[:n]
                stick_out[:, inside] = (s == 0)[:, None]
            if first is None:
                break
            y = sol.sol(t1)
            e = first
            q, v = y[:n], y[n:]
            if s[e] == 0:
                s[e] = 1.0 if self.forces(t1, q, v, s)[e] > 0 else -1.0
            else:
                s[e] = 0.0
                phi = self.forces(t1, q, v, s)
                if abs(phi[e]) > self.limits(q)[0][e]:
                    s[e] = 1.0 if phi[e] > 0 else -1.0
                else:
                    _, stuck, g_held, _, _ = self._sets(s)
                    lam = np.linalg.solve(g_held, b[stuck] @ v)
                    y[n:] = v - self.m_inv @ b[stuck].T @ lam
            switches += 1 + self._cascade(t1, y, s)
            t0 = t1
        return q_out, stick_out, switches
