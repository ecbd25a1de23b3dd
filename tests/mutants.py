"""Mutation check of the test suite: does each deliberate single-line bug make a test fail?

Not part of CI (pytest does not collect it: its name does not start with ``test_``). Run it
from the repository with the project's Python:

    .venv/bin/python tests/mutants.py             # every mutant, sequentially (slow)
    .venv/bin/python tests/mutants.py --list      # the mutants, and whether their lines exist
    .venv/bin/python tests/mutants.py --only zero_crossing_at_step_end --all-tests

For each mutant it copies ``src/``, ``tests/`` and ``pyproject.toml`` of a snapshot of the
repository (taken once at the start, so that edits made meanwhile do not leak in) to a
temporary directory, replaces one exact line in the copy, checks that Python imports
``frictionride`` from the copy (``PYTHONPATH=<copy>/src`` ahead of the editable install), and
runs that mutant's test files there, one pytest at a time, each copy with its own numba and
Green's function caches (a shared cache would hand a mutant the unmutated compiled kernel or
track). A mutant is *killed* when pytest fails, *survives* when it passes. The unmutated copy
runs every mutant's tests first; a test that fails there (the tree is being edited) is
deselected from the mutants' runs and reported, and a mutant whose files cannot even be
collected unmutated is reported as not judged.

Every original line must be found exactly once (after its anchor line, where one is given):
when the code moves, the script stops and says which mutant to update.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

KERNEL = "src/frictionride/kernel.py"
VECTOR = "src/frictionride/_vector.py"
JIT = "src/frictionride/_jit.py"
KERNEL_TESTS = ("tests/test_friction_references.py", "tests/test_kernel.py")


@dataclass(frozen=True)
class Mutant:
    name: str
    path: str  # relative to the repository
    original: str  # the whole line, indentation included
    replacement: str
    tests: tuple[str, ...]  # pytest arguments: files or node ids, relative to the repository
    anchor: str | None = None  # the original is searched after the first line equal to this
    must_kill: bool = False  # the new analytic tests must kill it (issue 10, item 6)
    why: str = field(default="", compare=False)


VEHICLE_EVENTS = "tests/test_vehicle_events.py"
SOLVES = "tests/test_solves.py"
VEHICLE_STREAMED = "tests/test_vehicle_streamed.py"

MUTANTS = [
    Mutant(
        "jit_reference_counts_kept",
        JIT,
        '            options["_nrt"] = False',
        "            pass",
        ("tests/test_jit.py",),
        why="nrt=False ignored: the vehicle kernel's steps compiled with reference counts",
    ),
    Mutant(
        "vehicle_breakaway_at_step_end",
        KERNEL,
        "    return min(max(th, 0.0), 1.0)",
        "    return 1.0",
        (VEHICLE_EVENTS,),
        why="a vehicle element's stick -> slip put at the end of its step (first order)",
    ),
    Mutant(
        "vehicle_join_at_step_end",
        KERNEL,
        "        return _zero_crossing(r0, ra0, ra1, h) / h",
        "        return 1.0",
        (VEHICLE_EVENTS,),
        why="a vehicle element's slip -> stick put at the end of its step (first order)",
    ),
    Mutant(
        "vehicle_split_trapezoid_dropped",
        KERNEL,
        "            a2_out[lane, o] += a2s[o] - 0.5 * (out0[o] * out0[o] + acc * acc)",
        "            a2_out[lane, o] += 0.0 * a2s[o]",
        (VEHICLE_EVENTS,),
        why="a vehicle's a_eff taken by the plain trapezoid across the switches' jumps",
    ),
    Mutant(
        "vehicle_losses_summed",
        KERNEL,
        "            end = max(end, g1 / (g1 - g0))",
        "            end += g1 / (g1 - g0)",
        (VEHICLE_EVENTS, VEHICLE_STREAMED),
        why="the wheels' losses starting in one step added, not joined",
    ),
    Mutant(
        "vehicle_hertz_loss_unlocated",
        KERNEL,
        "    if hertz and contacts[lane, i, CHZ] != 0.0:",
        "    if False:",
        (VEHICLE_EVENTS, VEHICLE_STREAMED),
        why="a Hertzian wheel's losses read from Q0 + dQ (0 in flight), not its compression",
    ),
    Mutant(
        "vehicle_lenoir_blind",
        KERNEL,
        "            work[0, e],",
        "            0.0,",
        (
            "tests/test_vehicles.py::test_general_kernel_on_the_eighth_stick_slip",
            f"{VEHICLE_EVENTS}::test_lenoir_friction_on_the_bogie_converges_to_the_reference",
            f"{VEHICLE_EVENTS}::test_lenoir_friction_on_the_wagon_converges_to_the_reference",
        ),
        why="the vehicle kernel's Lenoir limits blind to the spring's deflection",
    ),
    Mutant(
        "vehicle_lanes_mixed",
        KERNEL,
        "            ent = entry[lane]",
        "            ent = entry[0]",
        ("tests/test_vehicles.py::test_a_vehicle_lane_gives_the_same_bits_alone_as_beside_others",),
        why="every lane's tail fed the first lane's force: lanes side by side not independent",
    ),
    Mutant(
        "vehicle_head_weight_dropped",
        KERNEL,
        "                    + w7 * rows[7, lane]",
        "                    + 0.0 * rows[7, lane]",
        ("tests/test_vehicles.py",),
        why="every eighth weight of the coupled heads lost (the wagon's chirps, the wheels' own)",
    ),
    Mutant(
        "vector_head_weight_repeated",
        VECTOR,
        "        p = [builder.fmul(_splat(builder, args[4 + k]), row_of(k)) for k in range(8)]",
        "        p = [builder.fmul(_splat(builder, args[4 + min(k, 6)]), row_of(k)) for k in range(8)]",
        ("tests/test_vector.py", "tests/test_vehicles.py"),
        why="the vectors' heads take the seventh weight for the eighth (four lanes at a time)",
    ),
    Mutant(
        "vector_run_lanes_mixed",
        VECTOR,
        "        cols = [builder.add(lane_v, ir.Constant(intp, WIDTH * half)) for half in range(2)]",
        "        cols = [builder.add(lane_v, ir.Constant(intp, 0 * half)) for half in range(2)]",
        ("tests/test_vector.py", "tests/test_vehicles.py"),
        why="the eight-lane heads read the first four lanes' rows for the second four",
    ),
    Mutant(
        "vector_tail_lanes_mixed",
        VECTOR,
        "        ent = builder.load(_at(builder, ent_ary.data, lane_v), align=8)",
        "        ent = _splat(builder, builder.load(builder.gep(ent_ary.data, [lane_v])))",
        ("tests/test_vector.py", "tests/test_vehicles.py"),
        why="the vectors' tails fed the first of their four lanes' force: lanes not independent",
    ),
    Mutant(
        "small_solve_rhs_unswapped",
        KERNEL,
        "            b[col] = b[piv]",
        "            b[col] = b[col]",
        (SOLVES,),
        why="the small solver's right-hand side not swapped with its pivot rows",
    ),
    Mutant(
        "vehicle_contact_inverse_transposed",
        KERNEL,
        "            out[x, j] = b[x]",
        "            out[j, x] = b[x]",
        ("tests/test_vehicles.py",),
        why="the coupled linear contacts (and a step's rest) solved by the transposed inverse",
    ),
    Mutant(
        "vehicle_prediction_slip_weights_dropped",
        KERNEL,
        "        row_msub(wk, o_hold + k, o_hold + k, o_g + k * m, 1, o_ps, 1, m)",
        "        row_msub(wk, o_hold + k, o_hold + k, o_g + k * m, 1, o_ps, 1, 0)",
        ("tests/test_vehicles.py",),
        why="the prediction's stuck holds blind to the slipping elements' forces",
    ),
    Mutant(
        "vehicle_prediction_pivots_ignored",
        KERNEL,
        "        src = order[order[m + k]] if k < n_s else -1",
        "        src = order[k] if k < n_s else -1",
        (SOLVES, "tests/test_vehicles.py"),
        why="the stuck set's right sides taken in the stuck order, not the pivots'",
    ),
    Mutant(
        "vehicle_prediction_lenoir_blind",
        KERNEL,
        "        row_limit(wk, o_fkz + e, o_fk + e, o_lk + e, o_d + e)",
        "        row_mul(wk, o_fkz + e, o_fk + e, o_fr + e)",
        (
            f"{VEHICLE_EVENTS}::test_lenoir_friction_on_the_bogie_converges_to_the_reference",
            f"{VEHICLE_EVENTS}::test_lenoir_friction_on_the_wagon_converges_to_the_reference",
        ),
        why="the prediction's Lenoir kinetic limit blind to the spring's deflection",
    ),
    Mutant(
        "vector_row_joins_unflagged",
        VECTOR,
        '    hit = b.select(b.fcmp_unordered("!=", stuck, _zeros()), over, rest)',
        '    hit = b.select(b.fcmp_unordered("!=", stuck, _zeros()), over, over)',
        ("tests/test_vector.py", "tests/test_vehicles.py"),
        why="the prediction never flags a slipping element coming to rest: joins missed",
    ),
    Mutant(
        "layered_pad_damping_sign",
        "src/frictionride/layered.py",
        "    z01[:, 0] = -(t.kp + t.cp * alpha)",
        "    z01[:, 0] = -(t.kp - t.cp * alpha)",
        ("tests/test_layered.py",),
        why="the pads' damping coupling rail and sleepers with the wrong sign",
    ),
    Mutant(
        "layered_half_plane",
        "src/frictionride/layered.py",
        "    upper = r.imag > 0 if offset >= 0 else r.imag < 0",
        "    upper = r.imag > 0",
        ("tests/test_layered.py",),
        why="the upper half plane's residues behind the load too",
    ),
    Mutant(
        "layered_roots_accepted_unchecked",
        "src/frictionride/layered.py",
        "        done[i] = 1 if settled else 0",
        "        done[i] = 1",
        ("tests/test_layered.py",),
        why="a frequency's continued roots kept whether the iteration found them or not",
    ),
    Mutant(
        "layered_error_estimate",
        "src/frictionride/layered.py",
        "    inner = slice(folds - folds // 2, folds + folds // 2 + 1)  # half as many aliases",
        "    inner = slice(0, 2 * folds + 1)",
        ("tests/test_layered.py",),
        why="the weights' error estimated against themselves",
    ),
    Mutant(
        "timoshenko_shear_coupling",
        "src/frictionride/layered.py",
        "    den[:, 2] -= t.kga * t.kga",
        "    den[:, 2] += t.kga * t.kga",
        ("tests/test_timoshenko.py",),
        why="the shear coupling kGA b taken with the wrong sign in the receptance",
    ),
    Mutant(
        "timoshenko_front_curvature",
        "src/frictionride/layered.py",
        "        * (a + u * (kappa + 0.5 * mu * u))",
        "        * (a + u * kappa)",
        ("tests/test_timoshenko.py",),
        why="the front's curvature term subtracted from the spectrum but not added back",
    ),
    Mutant(
        "timoshenko_rotation_kept",
        "src/frictionride/parameters.py",
        "        kept = np.take_along_axis(lam, order[:, :-2], axis=1)  # the rotation pair dropped",
        "        kept = lam",
        ("tests/test_timoshenko.py",),
        why="the undamped rotation branch taken into the cut's decay rate",
    ),
    Mutant(
        "timoshenko_error_estimate",
        "src/frictionride/layered.py",
        "        alias = 8.0 * c2 / min(rho, 30.0) if rho >= 8.0 else c2",
        "        alias = 0.1 * c2 / min(rho, 30.0) if rho >= 8.0 else c2",
        ("tests/test_timoshenko.py",),
        why="the weights' error estimate eighty times too hopeful",
    ),
    Mutant(
        "timoshenko_first_arrival",
        "src/frictionride/layered.py",
        "        c = max(math.sqrt(self.kga / self.m), math.sqrt(self.ei / self.rho_i))",
        "        c = min(math.sqrt(self.kga / self.m), math.sqrt(self.ei / self.rho_i))",
        ("tests/test_timoshenko.py",),
        why="the weights zeroed until the slower (shear) wave arrives",
    ),
    Mutant(
        "layered_sleeper_stiffness",
        "src/frictionride/parameters.py",
        '        math.sqrt((kp + kb) / v["track.sleeper_mass_kg_per_m"]),',
        '        math.sqrt(kb / v["track.sleeper_mass_kg_per_m"]),',
        ("tests/test_layered.py",),
        why="the sleepers' own frequency without the pads",
    ),
    Mutant(
        "friction_sign",
        KERNEL,
        "    return (-ko * zr - co * vr - sf + p) * inv_mu",
        "    return (-ko * zr - co * vr + sf + p) * inv_mu",
        KERNEL_TESTS,
        why="kinetic friction pushes the slip on instead of opposing it",
    ),
    Mutant(
        "damper_factor",
        KERNEL,
        "        x[IDAMP, w] = 1.0 / (1.0 + 0.5 * dt * x[CO, w] * x[IMU, w])",
        "        x[IDAMP, w] = 1.0 / (1.0 + dt * x[CO, w] * x[IMU, w])",
        KERNEL_TESTS,
        why="the damper taken implicitly over the step, not trapezoidally",
    ),
    Mutant(
        "convolution_weight",
        "src/frictionride/convolution.py",
        "        c = dt_s / 6.0 * (g[m - 1] + 4.0 * g[m] + g[m + 1])",
        "        c = dt_s / 6.0 * (g[m - 1] + 4.0 * g[m] + 2.0 * g[m + 1])",
        ("tests/test_convolution.py", "tests/test_kernel.py"),
        why="eq. (13)'s product trapezoid weight",
    ),
    Mutant(
        "dropped_exponential_term",
        KERNEL,
        "    for k in range(n_poles):",
        "    for k in range(n_poles - 1):",
        ("tests/test_kernel.py", "tests/test_convolution.py"),
        why="the recursive tail's last term never set",
    ),
    Mutant(
        "track_damping_envelope",
        "src/frictionride/track.py",
        "            out[j] = math.exp(-sigma * s) * math.sqrt(s) * scale * integral",
        "            out[j] = math.exp(-0.5 * sigma * s) * math.sqrt(s) * scale * integral",
        ("tests/test_track.py",),
        anchor="def _green_samples(t_s, sigma, w0sq, a, speed, mass, u_min, phase_per_panel, x_gl, w_gl, out):",
        why="exp(-c t / 4m) instead of exp(-c t / 2m)",
    ),
    Mutant(
        "ore_constant",
        "src/frictionride/irregularity.py",
        "OMEGA_C_RAD_PER_M = 0.8246",
        "OMEGA_C_RAD_PER_M = 0.8",
        ("tests/test_irregularity.py",),
        why="ORE B176's Omega_c",
    ),
    Mutant(
        "a_eff_definition",
        "src/frictionride/metrics.py",
        "    return float(np.sqrt(max(sum_sq - ends, 0.0) / (n - 1)))",
        "    return float(np.sqrt(max(sum_sq, 0.0) / n))",
        ("tests/test_metrics.py",),
        why="the squares' plain mean (both ends whole) instead of the trapezoid",
    ),
    Mutant(
        "stick_count",
        "src/frictionride/metrics.py",
        "        stick_steps += 1 if stick[i] > 0.5 else 0",
        "        stick_steps += 1 if stick[i] <= 0.5 else 0",
        ("tests/test_metrics.py",),
        why="slip steps counted as stick",
    ),
    Mutant(
        "slip_events_direction",
        "src/frictionride/metrics.py",
        "        slip_events += 1 if (stick[i - 1] > 0.5) & (stick[i] <= 0.5) else 0",
        "        slip_events += 1 if (stick[i - 1] <= 0.5) & (stick[i] > 0.5) else 0",
        ("tests/test_metrics.py",),
        why="slip -> stick transitions counted as slip events",
    ),
    Mutant(
        "wb_q4",
        "src/frictionride/standards.py",
        "        (np.array([-w3]), arithmetic.roots([1.0, w4 / p.q4, w4 * w4]), w4 * w4 / w3, p.f4_hz),",
        "        (np.array([-w3]), arithmetic.roots([1.0, w4 * p.q4, w4 * w4]), w4 * w4 / w3, p.f4_hz),",
        ("tests/test_comfort.py",),
        why="Q4 of the Wb transition factor inverted",
    ),
    Mutant(
        "optimum_average",
        "src/frictionride/aggregate.py",
        "        curve = ensemble_average(values, power)",
        "        curve = np.nanmedian(values, axis=1)",
        ("tests/test_aggregate.py",),
        why="the ensemble median instead of the ensemble value",
    ),
    Mutant(
        "optimum_vertex",
        "src/frictionride/aggregate.py",
        "    x_min = 0.5 * (x0 + x1) - slope01 / (2.0 * curvature)",
        "    x_min = 0.5 * (x1 + x2) - slope01 / (2.0 * curvature)",
        ("tests/test_aggregate.py",),
        why="the parabola's vertex from the wrong pair",
    ),
    Mutant(
        "breakaway_at_step_start",
        KERNEL,
        "        th = min(max(th, 0.0), 1.0)",
        "        th = 0.0",
        ("tests/test_friction_references.py",),
        must_kill=True,
        why="stick -> slip put at the step's start in _advance",
    ),
    Mutant(
        "zero_crossing_at_step_end",
        KERNEL,
        "    return 0.5 * (lo + hi)",
        "    return dt",
        ("tests/test_friction_references.py",),
        anchor="def _zero_crossing(v0, a0, a1, dt):",
        must_kill=True,
        why="slip -> stick join put at the step's end",
    ),
    Mutant(
        "stick_count_skips_first_sample",
        "src/frictionride/metrics.py",
        "        stick_steps += 1 if stick[i] > 0.5 else 0",
        "        stick_steps += 1 if (stick[i] > 0.5) & (i > 0) else 0",
        (
            "tests/test_metrics.py::test_stick_counts_at_the_section_edges",
            "tests/test_metrics.py::test_a_long_section_stuck_at_its_first_sample_only",
        ),
        must_kill=True,
        why="the first sample's stick flag not counted",
    ),
    Mutant(
        "coupled_contacts_flight_carries",
        KERNEL,
        "    return -q0, 0.0",
        "    return 0.0, 0.0",
        (SOLVES,),
        why="a coupled Hertzian wheel in flight given its static load",
    ),
    Mutant(
        "coupled_contacts_nan_settles",
        KERNEL,
        "            if not abs(res[i]) <= 1e-15 * (coef[i, 2] + abs(d[i])):  # (NaN: not settled)",
        "            if abs(res[i]) > 1e-15 * (coef[i, 2] + abs(d[i])):",
        (SOLVES,),
        why="a coupled contact solve that is not a number taken as settled",
    ),
    Mutant(
        "contact_newton_never_misses",
        KERNEL,
        "    miss = 1.0",
        "    miss = 0.0",
        (SOLVES,),
        anchor="def _contact(e, kh, inv_denom, hertz, ch, d0, q0, c0):",
        why="the eighth's Hertzian contact Newton solve never says it did not settle",
    ),
    Mutant(
        "eighth_contact_misses_not_counted",
        KERNEL,
        "                _count_unsettled(counts_out, w, 1, n)",
        "                pass",
        (SOLVES,),
        why="the eighth's unsettled contact solves not counted: its runs never refused",
    ),
    Mutant(
        "eighth_switch_slips_not_counted",
        KERNEL,
        "                    x[A_SLIP, w] += 1.0  # the running sums' row",
        "                    pass",
        ("tests/test_section.py", "tests/test_streamed.py"),
        why="the lanes kernel's stick -> slip transitions, counted where a lane switches, lost",
    ),
    Mutant(
        "eighth_prediction_blind_to_stribeck",
        KERNEL,
        "    law = x[LAWC, w] if general else CONSTANT",
        "    law = CONSTANT",
        ("tests/test_laws.py::test_permanent_slip_matches_naive_to_rounding",),
        why="the lanes kernel's one prediction taking a Stribeck lane's slip at constant friction",
    ),
    Mutant(
        "eighth_prediction_blind_to_hertz",
        KERNEL,
        "    hertz = x[HZ, w] if general else 0.0",
        "    hertz = 0.0",
        ("tests/test_laws.py::test_hertz_contact_matches_naive_to_rounding_through_flight",),
        why="the lanes kernel's one prediction taking a Hertzian wheel's contact as linear",
    ),
    Mutant(
        "stribeck_pass_coupling_dropped",
        KERNEL,
        "            small[e, f] *= 0.5 * h * slope",
        "            small[e, f] *= 0.0",
        (SOLVES, "tests/test_vehicles.py::test_general_kernel_on_the_eighth_stick_slip"),
        why="a vehicle's Stribeck Newton pass blind to the forces' effect on the rates",
    ),
    Mutant(
        "vehicle_sink_block_forgets_stick",
        KERNEL,
        "    hertz = gap_blk.shape[2] > 0",
        "    hertz = gap_blk.shape[2] > 0\n    esum[:, 2] = 0.0",
        (VEHICLE_STREAMED,),
        why="a vehicle's stick -> slip transition across two blocks of steps not counted",
    ),
    Mutant(
        "vehicle_sink_rest_in_partials",
        KERNEL,
        "        sums[k, V_R0 + j_lo + c - c_lo - n_full] = values[c]",
        "        sums[k, V_T0] += values[c]",
        (VEHICLE_STREAMED,),
        why="a vehicle section's last n % 4 samples lost from its sums of squares",
    ),
    Mutant(
        "vehicle_sink_loss_edge_unseen",
        KERNEL,
        "        out |= j_lo > 0 and g[i, 1 - (j_lo & 1)] <= 0.0",
        "        out |= False",
        (f"{VEHICLE_STREAMED}::test_a_vehicles_metrics_do_not_depend_on_the_block",),
        why="a wheel out of contact at a block's last sample and back in the next block: "
        "the return's fraction of the step lost",
    ),
    Mutant(
        "vehicle_sink_stick_carry_lost",
        KERNEL,
        "    prev = esum[row, 2]",
        "    prev = 0.0",
        (f"{VEHICLE_STREAMED}::test_a_vehicles_metrics_do_not_depend_on_the_block",),
        why="an element's stick -> slip transition across two blocks not counted",
    ),
    Mutant(
        "vehicle_sink_partials_misaligned",
        KERNEL,
        "    while col < c_mid and (j_lo + col - c_lo) & 3 != 0:",
        "    while col < c_mid and (j_lo + col - c_lo) & 3 == 4:",
        (f"{VEHICLE_STREAMED}::test_a_vehicles_metrics_do_not_depend_on_the_block",),
        why="a block that starts at a section sample not a multiple of 4: its samples four at "
        "a time into the wrong partials (the sums' bits)",
    ),
    Mutant(
        "vehicle_filter_tail_dropped",
        KERNEL,
        "    while n_dec > 0 and n < (n_dec - 1) * down + half:",
        "    while n < 0:",
        (VEHICLE_STREAMED,),
        why="the filtered outputs near the run's end left incomplete (every layout)",
    ),
    Mutant(
        "stribeck_velocity_doubled",
        KERNEL,
        "    x = speed / vs",
        "    x = speed / (2.0 * vs)",
        (
            f"{VEHICLE_EVENTS}::test_stribeck_friction_on_the_bogie_converges_to_the_reference",
            f"{VEHICLE_EVENTS}::test_stribeck_friction_on_the_wagon_converges_to_the_reference",
        ),
        why="Stribeck's law falling from Fs at twice its speed (the naive reference alone)",
    ),
    Mutant(
        "hertz_one_percent_stiff",
        KERNEL,
        "    return ch * np.sqrt(d0 + d) * (d0 + d) - q0, d0 + d, miss",
        "    return 1.01 * (ch * np.sqrt(d0 + d) * (d0 + d) - q0), d0 + d, miss",
        (
            f"{VEHICLE_EVENTS}::test_hertzian_contact_on_the_bogie_converges_to_the_reference",
            f"{VEHICLE_EVENTS}::test_hertzian_contact_on_the_wagon_converges_to_the_reference",
        ),
        why="an uncoupled Hertzian wheel's dynamic force 1 % large (the naive reference alone)",
    ),
    Mutant(
        "lenoir_kinetic_slope_dropped",
        KERNEL,
        "    return max(0.0, fs + ls * zr), max(0.0, fk + lk * zr)",
        "    return max(0.0, fs + ls * zr), max(0.0, fk)",
        (
            f"{VEHICLE_EVENTS}::test_lenoir_friction_on_the_bogie_converges_to_the_reference",
            f"{VEHICLE_EVENTS}::test_lenoir_friction_on_the_wagon_converges_to_the_reference",
        ),
        why="Lenoir's kinetic limit blind to the deflection (the naive reference alone)",
    ),
]


class MutantLineError(SystemExit):
    pass


def _locate(text: str, mutant: Mutant) -> int:
    """Index of the mutant's original line in ``text``'s lines; raises when it is missing or
    ambiguous."""
    lines = text.splitlines()
    start = 0
    if mutant.anchor is not None:
        anchors = [i for i, line in enumerate(lines) if line == mutant.anchor]
        if len(anchors) != 1:
            raise MutantLineError(
                f"mutant {mutant.name}: anchor {mutant.anchor!r} found "
                f"{len(anchors)} times in {mutant.path}; update the mutant"
            )
        start = anchors[0] + 1
    hits = [i for i, line in enumerate(lines) if i >= start and line == mutant.original]
    if mutant.anchor is not None:
        hits = hits[:1]
    if len(hits) != 1:
        raise MutantLineError(
            f"mutant {mutant.name}: line {mutant.original!r} found "
            f"{len(hits)} times in {mutant.path}; the code moved: update "
            "the mutant"
        )
    return hits[0]


def check_lines(root: Path, mutants) -> None:
    """Fail loudly, naming every mutant whose line is gone."""
    problems = []
    for m in mutants:
        try:
            _locate((root / m.path).read_text(), m)
        except MutantLineError as exc:
            problems.append(str(exc))
        for arg in m.tests:
            if not (root / arg.split("::")[0]).is_file():
                problems.append(f"mutant {m.name}: test file {arg} does not exist")
    if problems:
        raise MutantLineError("\n".join(problems))


def _copy_tree(src_root: Path, dst_root: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", "*.egg-info")
    for name in ("src", "tests"):
        shutil.copytree(src_root / name, dst_root / name, ignore=ignore)
    shutil.copy2(src_root / "pyproject.toml", dst_root / "pyproject.toml")


def _apply(copy: Path, mutant: Mutant) -> None:
    path = copy / mutant.path
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    i = _locate(text, mutant)
    ending = lines[i][len(lines[i].rstrip("\r\n")) :]
    lines[i] = mutant.replacement + ending
    path.write_text("".join(lines))


def _env(copy: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy / "src") + (
        os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else ""
    )
    env["NUMBA_CACHE_DIR"] = str(copy / ".numba_cache")
    env["FRICTIONRIDE_CACHE_DIR"] = str(copy / ".frictionride_cache")
    env.pop("NUMBA_DISABLE_JIT", None)
    return env


def _check_import(copy: Path, env: dict) -> None:
    out = subprocess.run(
        [sys.executable, "-c", "import frictionride; print(frictionride.__file__)"],
        cwd=copy,
        env=env,
        capture_output=True,
        text=True,
    )
    where = Path(out.stdout.strip() or "?").resolve()
    if out.returncode != 0 or copy.resolve() not in where.parents:
        raise SystemExit(f"the copy at {copy} is not what Python imports: {where}\n{out.stderr}")


@dataclass
class PytestRun:
    status: str  # passed, failed, error (no test run: collection or usage error), timeout
    seconds: float
    output: str

    @property
    def tail(self) -> str:
        return "\n".join(self.output.strip().splitlines()[-12:])

    def failures(self) -> list[str]:
        """Node ids of the failed and erroring tests (from ``-rfE``)."""
        ids = []
        for line in self.output.splitlines():
            for tag in ("FAILED ", "ERROR "):
                if line.startswith(tag):
                    ids.append(line[len(tag) :].split(" - ")[0].strip())
        return ids


def run_pytest(copy: Path, tests, stop_first: bool, timeout_s: float, deselect=()) -> PytestRun:
    env = _env(copy)
    _check_import(copy, env)
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "--no-header",
        "-rfE",
        *(["-x"] if stop_first else []),
        *(f"--deselect={node}" for node in deselect),
        *tests,
    ]
    started = time.perf_counter()
    try:
        proc = subprocess.run(
            cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout_s
        )
    except subprocess.TimeoutExpired as exc:
        return PytestRun("timeout", time.perf_counter() - started, str(exc.stdout or ""))
    status = {0: "passed", 1: "failed"}.get(proc.returncode, "error")
    return PytestRun(status, time.perf_counter() - started, proc.stdout + proc.stderr)


def _covers(test_arg: str, node: str) -> bool:
    """Whether the pytest argument ``test_arg`` (a file or a node id) selects ``node``."""
    return node == test_arg or node.startswith(test_arg + "::") or node.startswith(test_arg + "[")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repo", type=Path, default=REPO)
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run these mutants only")
    parser.add_argument("--list", action="store_true", help="list the mutants and stop")
    parser.add_argument(
        "--all-tests",
        action="store_true",
        help="run every test of the mutant's files (no -x), to see which fail",
    )
    parser.add_argument(
        "--no-baseline",
        action="store_true",
        help="skip the unmutated run (only if it was just seen to pass)",
    )
    parser.add_argument("--keep", action="store_true", help="keep the temporary copies")
    parser.add_argument("--timeout", type=float, default=3600.0, help="seconds per pytest")
    args = parser.parse_args(argv)

    mutants = MUTANTS
    if args.only:
        unknown = set(args.only) - {m.name for m in MUTANTS}
        if unknown:
            parser.error(f"unknown mutants: {', '.join(sorted(unknown))}")
        mutants = [m for m in MUTANTS if m.name in args.only]
    repo = args.repo.resolve()
    check_lines(repo, mutants)
    if args.list:
        for m in mutants:
            print(f"{m.name:32s} {m.path}: {m.why}{'  [must kill]' if m.must_kill else ''}")
        return 0

    work = Path(tempfile.mkdtemp(prefix="frictionride-mutants-"))
    try:
        snapshot = work / "snapshot"
        snapshot.mkdir()
        _copy_tree(repo, snapshot)
        check_lines(snapshot, mutants)  # the snapshot is what the mutants are made from
        broken: list[str] = []  # tests that fail unmutated
        if not args.no_baseline:
            files = sorted({t for m in mutants for t in m.tests})
            base = work / "baseline"
            base.mkdir()
            _copy_tree(snapshot, base)
            run = run_pytest(base, files, stop_first=False, timeout_s=args.timeout)
            broken = run.failures()
            print(f"baseline (unmutated): {run.status} in {run.seconds:.0f} s", flush=True)
            if run.status == "timeout" or (run.status != "passed" and not broken):
                print(run.tail)
                print("the unmutated copy cannot run its tests: no mutant can be judged")
                return 2
            for node in broken:
                print(f"  fails unmutated, left out of the mutants' runs: {node}")
            if not args.keep:
                shutil.rmtree(base, ignore_errors=True)
        results = []
        for m in mutants:
            deselect = [node for node in broken if any(_covers(t, node) for t in m.tests)]
            if any("::" not in node for node in deselect):
                print(f"{m.name:32s} not judged (its test files do not collect unmutated)")
                results.append((m, "unjudged", False))
                continue
            copy = work / m.name
            copy.mkdir()
            _copy_tree(snapshot, copy)
            _apply(copy, m)
            run = run_pytest(
                copy,
                m.tests,
                stop_first=not args.all_tests,
                timeout_s=args.timeout,
                deselect=deselect,
            )
            killed = run.status != "passed"
            results.append((m, run.status, killed))
            verdict = "killed" if killed else "SURVIVED"
            print(f"{m.name:32s} {verdict:8s} ({run.status}, {run.seconds:.0f} s)", flush=True)
            if killed:
                shown = run.failures() if run.status == "failed" else [run.tail]
                for line in shown:
                    print(f"    {line}")
            if not args.keep:
                shutil.rmtree(copy, ignore_errors=True)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
        else:
            print(f"copies kept in {work}")

    judged = [(m, k) for m, status, k in results if status != "unjudged"]
    killed = sum(k for _, k in judged)
    print(
        f"\nscore: {killed}/{len(judged)} killed"
        + (f" ({len(results) - len(judged)} not judged)" if len(judged) < len(results) else "")
    )
    survivors = [m for m, k in judged if not k]
    for m in survivors:
        print(f"  survived: {m.name} ({m.path}: {m.why}); tests run: {' '.join(m.tests)}")
    missed = [m.name for m, status, k in results if m.must_kill and not k]
    if missed:
        print(f"MUST-KILL mutants not killed: {', '.join(missed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
