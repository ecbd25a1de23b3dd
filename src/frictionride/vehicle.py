"""A vehicle as data: rigid bodies, the suspension elements between them, its wheels.

A vehicle is described by its generalised coordinates (vertical displacements in m and
pitch angles in rad, positive downward and nose down, every one measured from static
equilibrium) and three kinds of parts, each a row of coefficients over those coordinates:

- a **body** has a mass and a pitch inertia; its centre moves by ``bounce . q`` and it
  pitches by ``pitch . q``, so that a point ``x`` ahead of its centre moves by
  ``(bounce + x pitch) . q``. A body that rests rigidly on another (the wagon's bogie frame
  on which the car body sits at the pivot) is a body whose rows are the other's;
- a **suspension element** joins a point of one body to a point of another: its deflection
  ``d = deflection . q`` (the upper point's displacement less the lower's, compression
  positive) carries a spring, a viscous damper and, optionally, a friction element with any
  of the friction laws;
- a **contact** is a wheel: its displacement ``wheel . q`` at ``x_m`` along the vehicle
  (ahead positive), its static load and its contact law.

The equations of motion the kernel integrates are, with M the bodies' mass matrix, B the
elements' rows, P the contacts', K and C the springs and dampers, phi the friction forces
(resisting the deflection's rate) and dQ the dynamic contact forces (pushing the wheels up):

    M q'' = -B^T (K B q + C B q' + phi) - P^T dQ

(docs/theory/vehicles.md). :func:`build` assembles the presets' layouts from the
parameter keys; :class:`Vehicle` can also be made directly, for any arrangement of bodies.
This module computes matrices and tables only: the equations live in the kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import arithmetic, kernel
from .parameters import FRICTION_LAWS, Parameters


@dataclass(frozen=True)
class Body:
    """A rigid body: ``mass_kg``, ``pitch_inertia_kg_m2`` (0: it does not pitch), and the
    rows over the vehicle's coordinates of its centre's displacement (m per coordinate) and
    its pitch angle (rad per coordinate)."""

    name: str
    mass_kg: float
    pitch_inertia_kg_m2: float
    bounce: np.ndarray
    pitch: np.ndarray

    def point(self, x_m: float) -> np.ndarray:
        """The row of the displacement of the point ``x_m`` ahead of the centre."""
        return self.bounce + x_m * self.pitch


@dataclass(frozen=True)
class Friction:
    """A friction element's law and limits at the static load: Fs, Fk (N), the Lenoir
    slopes of both limits in the element's deflection (N/m), the Stribeck velocity (m/s)
    and exponent."""

    law: str
    static_n: float
    kinetic_n: float
    lenoir_static_n_per_m: float = 0.0
    lenoir_kinetic_n_per_m: float = 0.0
    stribeck_velocity_ms: float = 0.01
    stribeck_exponent: float = 2.0


@dataclass(frozen=True)
class Element:
    """A suspension element: spring (N/m), viscous damper (N s/m) and optional friction
    element (:class:`Friction`, None for none) on the deflection ``deflection . q`` (m)."""

    name: str
    deflection: np.ndarray
    stiffness_n_per_m: float
    damping_ns_per_m: float
    friction: Friction | None = None


@dataclass(frozen=True)
class Contact:
    """A wheel on the rail: its displacement row, its place ``x_m`` along the vehicle
    (ahead positive), static load (N), contact stiffness (N/m; of the Hertz law at the
    static load) and law (``linear`` or ``hertz``)."""

    name: str
    x_m: float
    wheel: np.ndarray
    static_load_n: float
    stiffness_n_per_m: float
    law: str = "linear"


@dataclass(frozen=True)
class Vehicle:
    """Bodies, suspension elements and contacts over named coordinates, and the car body
    points whose acceleration a run reports (``outputs``: name and row; the first is the
    car body's centre)."""

    layout: str
    coordinates: tuple[str, ...]
    bodies: tuple[Body, ...]
    elements: tuple[Element, ...]
    contacts: tuple[Contact, ...]
    outputs: tuple[tuple[str, np.ndarray], ...]
    geometry: dict = field(default_factory=dict)

    @property
    def n_coordinates(self) -> int:
        return len(self.coordinates)

    def mass_matrix(self) -> np.ndarray:
        """M = Sum over bodies of m b b^T + I p p^T (kg, kg m^2)."""
        n = self.n_coordinates
        m = np.zeros((n, n))
        for body in self.bodies:
            m += body.mass_kg * np.outer(body.bounce, body.bounce)
            if body.pitch_inertia_kg_m2:
                m += body.pitch_inertia_kg_m2 * np.outer(body.pitch, body.pitch)
        return m

    def element_rows(self) -> np.ndarray:
        return np.array([e.deflection for e in self.elements], dtype=np.float64)

    def contact_rows(self) -> np.ndarray:
        return np.array([c.wheel for c in self.contacts], dtype=np.float64)

    def output_rows(self) -> np.ndarray:
        return np.array([row for _, row in self.outputs], dtype=np.float64)

    @property
    def contact_positions_m(self) -> np.ndarray:
        return np.array([c.x_m for c in self.contacts])

    def element_table(self) -> np.ndarray:
        """The kernel's element table (:data:`kernel.ELEMENT_FIELDS`, by name), SI."""
        table = np.zeros((len(self.elements), len(kernel.ELEMENT_FIELDS)))
        col = {name: i for i, name in enumerate(kernel.ELEMENT_FIELDS)}
        for row, e in zip(table, self.elements):
            f = e.friction
            row[col["k"]] = e.stiffness_n_per_m
            row[col["c"]] = e.damping_ns_per_m
            row[col["friction"]] = 0.0 if f is None else 1.0
            row[col["law"]] = 0.0 if f is None else float(FRICTION_LAWS.index(f.law))
            if f is not None:
                row[col["fs"]] = f.static_n
                row[col["fk"]] = f.kinetic_n
                row[col["lenoir_fs"]] = f.lenoir_static_n_per_m
                row[col["lenoir_fk"]] = f.lenoir_kinetic_n_per_m
                row[col["stribeck_v"]] = f.stribeck_velocity_ms
                row[col["stribeck_exp"]] = f.stribeck_exponent
            else:
                row[col["stribeck_v"]] = 1.0
                row[col["stribeck_exp"]] = 1.0
        return table

    def contact_table(self) -> np.ndarray:
        """The kernel's contact table (:data:`kernel.CONTACT_FIELDS`, by name), SI."""
        table = np.zeros((len(self.contacts), len(kernel.CONTACT_FIELDS)))
        col = {name: i for i, name in enumerate(kernel.CONTACT_FIELDS)}
        for row, c in zip(table, self.contacts):
            row[col["kh"]] = c.stiffness_n_per_m
            row[col["hertz"]] = 1.0 if c.law == "hertz" else 0.0
            row[col["q0"]] = c.static_load_n
        return table

    def step_matrices(self, dt_s: float) -> tuple[np.ndarray, ...]:
        """The matrices of the kernel's step at ``dt_s`` (:func:`kernel.run_vehicle_lanes`):
        A^-1 with A = M + dt/2 B^T C B (the damper taken trapezoidally), Y = A^-1 B^T,
        W = B Y, M^-1 B^T and B M^-1 B^T (a switch's jump and a join's projection), then M
        and B^T C B themselves (for the rest of a step after a switch)."""
        m = self.mass_matrix()
        b = self.element_rows()
        c = np.array([e.damping_ns_per_m for e in self.elements])
        bcb = arithmetic.matmul(b.T * c, b)
        a = m + 0.5 * dt_s * bcb
        a_inv = arithmetic.inv(a)
        y = arithmetic.matmul(a_inv, b.T)
        m_inv_bt = arithmetic.solve(m, b.T)
        return a_inv, y, arithmetic.matmul(b, y), m_inv_bt, arithmetic.matmul(b, m_inv_bt), m, bcb

    def start(self, r0_m: np.ndarray, slope0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates and velocities at the start: every wheel on the profile (``r0_m``,
        and ``slope0`` its rate, m/s), every element at its static deflection (d = 0), the
        least-squares solution where the layout cannot meet both (the presets can)."""
        lhs = np.vstack([self.contact_rows(), self.element_rows()])
        zeros = np.zeros(len(self.elements))
        q0 = arithmetic.lstsq(lhs, np.concatenate([r0_m, zeros]))
        v0 = arithmetic.lstsq(lhs, np.concatenate([slope0, zeros]))
        return q0, v0

    def check(self) -> None:
        """Refuse a vehicle the kernel cannot integrate: a singular mass matrix (a
        coordinate no body moves), rows of the wrong length, no contact or no output."""
        n = self.n_coordinates
        rows = (
            [b.bounce for b in self.bodies]
            + [b.pitch for b in self.bodies]
            + [e.deflection for e in self.elements]
            + [c.wheel for c in self.contacts]
            + [r for _, r in self.outputs]
        )
        if any(np.shape(r) != (n,) for r in rows):
            raise ValueError(f"every row of a vehicle has its {n} coordinates")
        if not self.contacts or not self.outputs:
            raise ValueError("a vehicle needs at least one contact and one output")
        if not self.elements:
            raise ValueError("a vehicle needs at least one suspension element")
        m = self.mass_matrix()
        if arithmetic.matrix_rank(m) < n:
            raise ValueError("the vehicle's mass matrix is singular: a coordinate moves no body")


def _unit(n: int, i: int) -> np.ndarray:
    row = np.zeros(n)
    row[i] = 1.0
    return row


def _friction(params: Parameters) -> Friction | None:
    if not params["vehicle.friction"]:
        return None
    ls, lk = params.lenoir_slopes_n_per_m
    return Friction(
        params["vehicle.friction_law"],
        params.static_friction_n,
        params.kinetic_friction_n,
        ls,
        lk,
        params["vehicle.stribeck_velocity_ms"],
        params["vehicle.stribeck_exponent"],
    )


def wheel_positions_m(params: Parameters) -> np.ndarray:
    """Where the layout's wheels sit along the vehicle, m, ahead positive, front first."""
    layout = params["vehicle.layout"]
    half_wb = 0.5 * params["vehicle.wheelbase_m"]
    if layout == "eighth":
        return np.array([0.0])
    if layout == "bogie":
        return np.array([half_wb, -half_wb])
    half_s = 0.5 * params["vehicle.bogie_spacing_m"]
    return np.array([half_s + half_wb, half_s - half_wb, -half_s + half_wb, -half_s - half_wb])


def build(params: Parameters) -> Vehicle:
    """The vehicle of ``params``' ``vehicle.layout`` with its keys' values.

    Every wheel has the mass ``vehicle.wheel_mass_kg`` and, between it and the body above,
    the spring, damper and friction element of the ``vehicle.*`` keys (the same friction
    law and limits at each: ``static_friction_kn`` is every friction element's Fs), and the
    contact of ``contact.law`` with ``vehicle.contact_stiffness_n_per_m``.

    - ``eighth``: car body over one wheel (the paper's model).
    - ``bogie``: the frame (``vehicle.bogie_frame_mass_kg`` plus the car body's share
      ``vehicle.carbody_mass_kg`` resting at its pivot, pitch inertia
      ``vehicle.bogie_pitch_inertia_kg_m2``) over two wheels ``vehicle.wheelbase_m`` apart.
      Its outputs: the pivot (the car body's share sits there).
    - ``wagon``: the car body (``vehicle.carbody_mass_kg``,
      ``vehicle.carbody_pitch_inertia_kg_m2``) resting at two pivots
      ``vehicle.bogie_spacing_m`` apart on two such frames, which move with the car body at
      the pivot and pitch about it; four wheels. Outputs: the car body's centre and the
      points over the front and the rear pivot.
    """
    layout = params["vehicle.layout"]
    mw = params["vehicle.wheel_mass_kg"]
    k = params["vehicle.suspension_stiffness_n_per_m"]
    c = params["vehicle.suspension_damping_ns_per_m"]
    kh = params["vehicle.contact_stiffness_n_per_m"]
    law = params["contact.law"]
    q0 = params.static_load_n
    friction = _friction(params)
    xs = wheel_positions_m(params)
    wb = params["vehicle.wheelbase_m"]
    if layout == "eighth":
        names = ("carbody_z_m", "wheel_z_m")
        n = 2
        body = Body("carbody", params["vehicle.carbody_mass_kg"], 0.0, _unit(n, 0), np.zeros(n))
        wheel = Body("wheel", mw, 0.0, _unit(n, 1), np.zeros(n))
        elements = (Element("suspension", body.bounce - wheel.bounce, k, c, friction),)
        contacts = (Contact("wheel", 0.0, wheel.bounce, q0, kh, law),)
        return Vehicle(
            layout, names, (body, wheel), elements, contacts, (("centre", body.bounce),), {}
        )
    if layout == "bogie":
        names = ("frame_z_m", "frame_pitch_rad", "wheel_1_z_m", "wheel_2_z_m")
        n = 4
        frame = Body(
            "frame",
            params["vehicle.bogie_frame_mass_kg"] + params["vehicle.carbody_mass_kg"],
            params["vehicle.bogie_pitch_inertia_kg_m2"],
            _unit(n, 0),
            _unit(n, 1),
        )
        frames = [(frame, 0.0)]
        outputs = (("centre", frame.bounce),)
        bodies = [frame]
        first_wheel = 2
        geometry = {"wheelbase_m": wb}
    else:
        names = (
            "carbody_z_m",
            "carbody_pitch_rad",
            "frame_1_pitch_rad",
            "frame_2_pitch_rad",
        ) + tuple(f"wheel_{i + 1}_z_m" for i in range(4))
        n = 8
        half_s = 0.5 * params["vehicle.bogie_spacing_m"]
        body = Body(
            "carbody",
            params["vehicle.carbody_mass_kg"],
            params["vehicle.carbody_pitch_inertia_kg_m2"],
            _unit(n, 0),
            _unit(n, 1),
        )
        frames = []
        for j, xp in enumerate((half_s, -half_s)):
            frame = Body(
                f"frame_{j + 1}",
                params["vehicle.bogie_frame_mass_kg"],
                params["vehicle.bogie_pitch_inertia_kg_m2"],
                body.point(xp),
                _unit(n, 2 + j),
            )
            frames.append((frame, xp))
        outputs = (
            ("centre", body.bounce),
            ("pivot_front", body.point(half_s)),
            ("pivot_rear", body.point(-half_s)),
        )
        bodies = [body] + [f for f, _ in frames]
        first_wheel = 4
        geometry = {"wheelbase_m": wb, "bogie_spacing_m": 2 * half_s}
    elements, contacts = [], []
    for i, x in enumerate(xs):
        frame, xp = frames[0] if len(frames) == 1 or x > 0 else frames[1]
        wheel = Body(f"wheel_{i + 1}", mw, 0.0, _unit(n, first_wheel + i), np.zeros(n))
        bodies.append(wheel)
        elements.append(
            Element(f"suspension_{i + 1}", frame.point(x - xp) - wheel.bounce, k, c, friction)
        )
        contacts.append(Contact(f"wheel_{i + 1}", float(x), wheel.bounce, q0, kh, law))
    return Vehicle(
        layout, names, tuple(bodies), tuple(elements), tuple(contacts), outputs, geometry
    )
