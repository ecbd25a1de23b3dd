"""Slow, obvious frequency-domain references for the vehicles with several wheels.

Nothing here comes from the package: the bogie and the wagon are written down again from
their description (rigid bodies, one spring, damper and friction element over each wheel,
one contact spring under each wheel), in coordinates of their own, and the track's
moving-frame receptance is derived again from the beam equation.

Conventions (the package's): displacements positive downward; a point ``u`` ahead of a
body's centre moves by ``z + u theta``; a suspension element's deflection is the upper
point's displacement less the wheel's; the vehicle runs towards +x at speed V, a wheel at
``x_i`` (ahead positive) riding the profile at ``V t + x_i``.

Harmonic steady state, every signal ``Re(Y e^{i w t})``:

    (-w^2 M + i w B^T C B + B^T K B) q + P^T dQ = 0              (free suspension)
    N^T (-w^2 M) N y + N^T P^T dQ = 0,  q = N y,  B N = 0        (locked: B q = 0)
    dQ = kH (P q - alpha dQ - r)                                  (linear contact)

with alpha_ij(w) the deflection under wheel i from a unit harmonic force at wheel j, both
moving with the vehicle (:func:`beam_receptance`); alpha = 0 on a rigid track.
"""

from __future__ import annotations

import math

import numpy as np

# --------------------------------------------------------------------------------------------
# the vehicles, from their description


class LinearVehicle:
    """Mass matrix, suspension rows B with their k and c, wheel rows P, wheel places (front
    first) and output rows (car body points) of a vehicle of rigid bodies over wheels."""

    def __init__(self, mass, brows, k, c, prows, x_wheels, orows, coordinates):
        self.mass = np.asarray(mass, dtype=float)
        self.brows = np.asarray(brows, dtype=float)
        self.k = np.asarray(k, dtype=float)
        self.c = np.asarray(c, dtype=float)
        self.prows = np.asarray(prows, dtype=float)
        self.x_wheels = np.asarray(x_wheels, dtype=float)
        self.orows = np.asarray(orows, dtype=float)
        self.coordinates = tuple(coordinates)


def _inertia(n, entries):
    """M = Sum m v v^T over (m, v) with v the row of a body's bounce or pitch."""
    m = np.zeros((n, n))
    for mass, row in entries:
        m += mass * np.outer(row, row)
    return m


def naive_bogie(v) -> LinearVehicle:
    """One side of a bogie: the frame (its own mass plus the car body's share, which rests
    rigidly at the pivot over the frame's centre) in bounce z and pitch t, wheels w1 (front,
    +L/2) and w2 (rear, -L/2). Coordinates (z, t, w1, w2)."""
    L = v["vehicle.wheelbase_m"]
    mf = v["vehicle.bogie_frame_mass_kg"] + v["vehicle.carbody_mass_kg"]
    jf = v["vehicle.bogie_pitch_inertia_kg_m2"]
    mw = v["vehicle.wheel_mass_kg"]
    z, t, w1, w2 = np.eye(4)
    mass = _inertia(4, [(mf, z), (jf, t), (mw, w1), (mw, w2)])
    # the frame over wheel 1 is at +L/2 of its centre, over wheel 2 at -L/2
    brows = [z + 0.5 * L * t - w1, z - 0.5 * L * t - w2]
    k = [v["vehicle.suspension_stiffness_n_per_m"]] * 2
    c = [v["vehicle.suspension_damping_ns_per_m"]] * 2
    return LinearVehicle(
        mass, brows, k, c, [w1, w2], [0.5 * L, -0.5 * L], [z], ("z", "t", "w1", "w2")
    )


def naive_wagon(v) -> LinearVehicle:
    """One side of a four-axle wagon: car body (mass, pitch inertia about its centre) in
    bounce z and pitch t; bogie frames at the pivots +-S/2 whose centres move with the car
    body there and which pitch (b1 front, b2 rear) about the pivot; wheels front to rear
    w1..w4 at S/2 + L/2, S/2 - L/2, -S/2 + L/2, -S/2 - L/2. Coordinates
    (z, t, b1, b2, w1, w2, w3, w4). Outputs: car body centre, front pivot, rear pivot."""
    L = v["vehicle.wheelbase_m"]
    S = v["vehicle.bogie_spacing_m"]
    mc = v["vehicle.carbody_mass_kg"]
    jc = v["vehicle.carbody_pitch_inertia_kg_m2"]
    mf = v["vehicle.bogie_frame_mass_kg"]
    jf = v["vehicle.bogie_pitch_inertia_kg_m2"]
    mw = v["vehicle.wheel_mass_kg"]
    z, t, b1, b2, w1, w2, w3, w4 = np.eye(8)
    front = z + 0.5 * S * t  # the front pivot's displacement
    rear = z - 0.5 * S * t
    mass = _inertia(
        8,
        [
            (mc, z),
            (jc, t),
            (mf, front),
            (jf, b1),
            (mf, rear),
            (jf, b2),
            (mw, w1),
            (mw, w2),
            (mw, w3),
            (mw, w4),
        ],
    )
    brows = [
        front + 0.5 * L * b1 - w1,
        front - 0.5 * L * b1 - w2,
        rear + 0.5 * L * b2 - w3,
        rear - 0.5 * L * b2 - w4,
    ]
    k = [v["vehicle.suspension_stiffness_n_per_m"]] * 4
    c = [v["vehicle.suspension_damping_ns_per_m"]] * 4
    x = [0.5 * S + 0.5 * L, 0.5 * S - 0.5 * L, -0.5 * S + 0.5 * L, -0.5 * S - 0.5 * L]
    return LinearVehicle(
        mass,
        brows,
        k,
        c,
        [w1, w2, w3, w4],
        x,
        [z, front, rear],
        ("z", "t", "b1", "b2", "w1", "w2", "w3", "w4"),
    )


def null_space(b, tol=1e-12):
    """An orthonormal basis (columns) of {q : b q = 0}, from the SVD."""
    _, sv, vt = np.linalg.svd(np.atleast_2d(b))
    rank = int(np.sum(sv > tol * sv.max()))
    return vt[rank:].T


# --------------------------------------------------------------------------------------------
# the beam under the moving vehicle


def beam_quartic(ei, m, k, c, v, omega):
    """Coefficients (highest first) of D(b) = EI b^4 + k - m (w - b V)^2 + i c (w - b V):
    the beam's dynamic stiffness at wavenumber b (in the frame moving with the load,
    xi = x - V t) for a load oscillating as e^{i w t} in that frame."""
    return np.array(
        [
            ei,
            0.0,
            -m * v * v,
            2.0 * m * omega * v - 1j * c * v,
            k - m * omega * omega + 1j * c * omega,
        ],
        dtype=complex,
    )


def beam_receptance(ei, m, k, c, v, omega, d):
    """alpha(w, d) = (1/2 pi) Int exp(i b d) / D(b) db (m/N): the deflection, in the frame
    moving at V, at d ahead of (d < 0: behind) a unit force F e^{i w t} moving with it.

    Derivation: the beam EI w'''' + m w_tt + c w_t + k w = F e^{i w t} delta(x - V t); with
    w = U(xi) e^{i w t}, xi = x - V t, d/dt -> i w - V d/dxi, and U = (1/2 pi) Int U^(b)
    e^{i b xi} db, d/dxi -> i b: (EI b^4 - m (w - b V)^2 + i c (w - b V) + k) U^ = F.
    Residues: for d >= 0 the contour closes in the upper half plane, alpha = i Sum over the
    roots with Im b > 0 of e^{i b d} / D'(b); for d < 0 in the lower, alpha = -i Sum over
    Im b < 0. (c > 0 and V below the critical speed: no root on the real axis.)"""
    coeffs = beam_quartic(ei, m, k, c, v, omega)
    roots = np.roots(coeffs)
    deriv = np.polyder(coeffs)
    if np.min(np.abs(roots.imag)) < 1e-12 * np.max(np.abs(roots)):
        raise ValueError("a root on the real axis")
    total = 0.0j
    for b in roots:
        if (d >= 0) == (b.imag > 0):
            total += np.exp(1j * b * d) / np.polyval(deriv, b)
    return 1j * total if d >= 0 else -1j * total


def beam_receptance_quad(ei, m, k, c, v, omega, d):
    """alpha(w, d) by numerical integration over the real wavenumber axis (a cross-check of
    :func:`beam_receptance`): Int_0^inf of [f(b) + f(-b)] cos(b d) + i [f(b) - f(-b)] sin(b d),
    f = 1/D, by scipy's quad (QAWF for the oscillating infinite range)."""
    import warnings

    from scipy.integrate import quad

    coeffs = beam_quartic(ei, m, k, c, v, omega)

    def f(b):
        return 1.0 / np.polyval(coeffs, b)

    even = [lambda b: (f(b) + f(-b)).real, lambda b: (f(b) + f(-b)).imag]
    odd = [lambda b: (f(b) - f(-b)).real, lambda b: (f(b) - f(-b)).imag]
    parts = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # QAWF's cycle warnings: the sum converges
        for fun in even + odd:
            parts.append(_part(quad, fun, fun in even, d))
    cos_part = parts[0] + 1j * parts[1]
    sin_part = parts[2] + 1j * parts[3]
    return (cos_part + 1j * sin_part) / (2.0 * np.pi)


def _part(quad, fun, even, d):
    """Int_0^inf fun(b) cos(b d) (even) or sin(b d) (odd) db."""
    if d == 0.0:
        if not even:
            return 0.0
        return quad(fun, 0.0, np.inf, limit=400, epsabs=0.0, epsrel=1e-11)[0]
    val = quad(
        fun, 0.0, np.inf, weight="cos" if even else "sin", wvar=abs(d), limlst=200, epsabs=1e-30
    )[0]
    return -val if (not even and d < 0) else val


def receptance_matrix(track, v, omega, x_wheels, method=beam_receptance):
    """alpha_ij(w) = alpha(w, x_i - x_j) for the wheels at ``x_wheels`` (ahead positive);
    ``track`` = (EI, m, k, c), or None for a rigid track (alpha = 0)."""
    n = len(x_wheels)
    if track is None:
        return np.zeros((n, n), dtype=complex)
    ei, m, k, c = track
    return np.array(
        [
            [method(ei, m, k, c, v, omega, x_wheels[i] - x_wheels[j]) for j in range(n)]
            for i in range(n)
        ]
    )


# --------------------------------------------------------------------------------------------
# the steady state


def harmonic_response(veh: LinearVehicle, omega, r_wheels, alpha=None, kh=1.68e9, locked=False):
    """Complex amplitudes ``(q, dQ, acc)`` of the coordinates, the contact forces (N) and
    the outputs' accelerations (m/s^2) for the profile's complex amplitudes ``r_wheels``
    under each wheel, with the track's receptance matrix ``alpha`` (None: rigid)."""
    n_c = len(r_wheels)
    n = veh.mass.shape[0]
    if alpha is None:
        alpha = np.zeros((n_c, n_c), dtype=complex)
    if locked:
        basis = null_space(veh.brows)
    else:
        basis = np.eye(n)
    zq = -(omega**2) * veh.mass
    if not locked:
        zq = zq + veh.brows.T @ np.diag(veh.k + 1j * omega * veh.c) @ veh.brows
    zy = basis.T @ zq @ basis
    p = veh.prows @ basis
    n_y = basis.shape[1]
    lhs = np.zeros((n_y + n_c, n_y + n_c), dtype=complex)
    lhs[:n_y, :n_y] = zy
    lhs[:n_y, n_y:] = p.T
    lhs[n_y:, :n_y] = -kh * p
    lhs[n_y:, n_y:] = np.eye(n_c) + kh * alpha
    rhs = np.concatenate([np.zeros(n_y), -kh * np.asarray(r_wheels, dtype=complex)])
    sol = np.linalg.solve(lhs, rhs)
    q = basis @ sol[:n_y]
    dq = sol[n_y:]
    return q, dq, -(omega**2) * (veh.orows @ q)


def natural_frequencies(veh: LinearVehicle, kh=1.68e9, locked=True):
    """Undamped natural angular frequencies (rad/s) of the vehicle on its contact springs
    over a rigid track (the free vibrations a start leaves on an undamped run)."""
    basis = null_space(veh.brows) if locked else np.eye(veh.mass.shape[0])
    stiff = kh * veh.prows.T @ veh.prows
    if not locked:
        stiff = stiff + veh.brows.T @ np.diag(veh.k) @ veh.brows
    ms = basis.T @ veh.mass @ basis
    ks = basis.T @ stiff @ basis
    lam = np.linalg.eigvals(np.linalg.solve(ms, ks))
    return np.sqrt(np.sort(lam.real))


def harmonic_fit(t, y, omegas):
    """Least-squares complex amplitudes Y_k (y ~ c + Sum Re(Y_k e^{i w_k t})) at the angular
    frequencies ``omegas``."""
    cols = [np.ones_like(t)]
    for w in omegas:
        cols += [np.cos(w * t), np.sin(w * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), y, rcond=None)
    return np.array([coef[1 + 2 * k] - 1j * coef[2 + 2 * k] for k in range(len(omegas))])


def smooth_ramp(t, t_ramp):
    """0 at t <= 0, 1 at t >= t_ramp, infinitely smooth between (h(u) / (h(u) + h(1 - u)),
    h(u) = exp(-1/u)): a start that leaves next to no free vibration."""
    if np.ndim(t) == 0:  # one time (the reference's integrator asks at every stage)
        u = min(max(float(t) / t_ramp, 0.0), 1.0)
        h0 = math.exp(-1.0 / u) if u > 0.0 else 0.0
        h1 = math.exp(-1.0 / (1.0 - u)) if u < 1.0 else 0.0
        return h0 / (h0 + h1)
    u = np.clip(np.asarray(t, dtype=float) / t_ramp, 0.0, 1.0)
    with np.errstate(divide="ignore", over="ignore"):
        h0 = np.where(u > 0, np.exp(-1.0 / np.where(u > 0, u, 1.0)), 0.0)
        h1 = np.where(u < 1, np.exp(-1.0 / np.where(u < 1, 1.0 - u, 1.0)), 0.0)
    return h0 / (h0 + h1)
