"""The results as Markdown (``benchmarks/results.md``, and the documentation's Performance page)."""

from __future__ import annotations


def markdown(res):
    m = res["per_step"]["methods"]
    lines = [
        f"Machine: {res['machine']}"
        + (f", {res['cpu_model']}, {res['vector_isa']}" if "cpu_model" in res else "")
        + (f"; measured {res['date_utc']} UTC" if "date_utc" in res else "")
        + f"; frictionride {res['version']}; "
        f"{'quick' if res['quick'] else 'full'} mode; `python benchmarks/run.py"
        f"{' --quick' if res['quick'] else ''}`.",
        "",
        "| one run, paper case at 120 km/h | distance | steps | ns per step |",
        "| --- | --- | --- | --- |",
    ]
    for name, row in m.items():
        lines.append(
            f"| {name} | {row['distance_m']:g} m | {row['steps']} | {row['ns_per_step']:.0f} |"
        )
    r = res["per_step"]["ratios"]
    lines += [
        "",
        f"Ratios, one run: direct / recursive {r['direct_over_recursive']:.0f}x; full / "
        f"recursive {r['full_over_recursive']:.0f}x and full / direct "
        f"{r['full_over_direct']:.1f}x on the full history's section.",
        "",
        "| distance | steps | recursive [s] | full history [s] |",
        "| --- | --- | --- | --- |",
    ]
    for row in res["growth"]:
        full = f"{row['full_s']:.3f}" if "full_s" in row else "–"
        lines.append(
            f"| {row['distance_m']:g} m | {row['steps']} | {row['recursive_s']:.3f} | {full} |"
        )
    lines += [
        "",
        "| lanes kernel (sweep mode) | history terms | threads | lanes | distance "
        "| ns per step·run | per core |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in res["sweep_kernel"]["rows"]:
        terms = (
            f"{row['exact_steps']} exact + {row['exponential_terms']} exponential"
            if row["exponential_terms"]
            else "every step of the history"
            if row["method"] == "full"
            else f"{row['exact_steps']} exact"
        )
        lines.append(
            f"| {row['method']} | {terms} | {row['threads']} | {row['lanes']} | "
            f"{row['distance_m']:g} m | {row['ns_per_step_run']:.1f} | "
            f"{row['ns_per_step_run_per_core']:.1f} |"
        )
    k = res["sweep_kernel"]["ratios"]
    lines += [
        "",
        f"Ratios, sweep mode on the same lanes: direct / recursive "
        f"{k['direct_over_recursive']:.0f}x; full / recursive "
        f"{k['full_over_recursive']:.0f}x on the four lanes full history runs, "
        f"{k['full_over_recursive_48_lanes']:.0f}x against recursive on 48 lanes.",
    ]
    lines += [
        "",
        "| Fig. 12 grid, second sweep of the process | runs | wall [s] | first sweep [s] "
        "| runs/s | ns per step·run | per core |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in res["throughput"]["rows"]:
        lines.append(
            f"| --jobs {row['jobs']} | {row['runs']} | {row['wall_s']:.1f} | "
            f"{row['first_wall_s']:.1f} | "
            f"{row['runs_per_s']:.1f} | {row['ns_per_step_run']:.1f} | "
            f"{row['ns_per_step_run_per_core']:.1f} |"
        )
    tp = res["throughput"]
    if tp.get("command_s") is not None:
        lines += [
            "",
            f"The whole command `frictionride sweep examples/fig12.toml --jobs 2` in a "
            f"fresh process (compiled code cached, Green's functions and fits computed "
            f"afresh): {tp['command_s']:.1f} s.",
        ]
    lines += [
        "",
        "| fig12's speeds x 61 friction values x 1 seed, warm | runs | wall [s] |",
        "| --- | --- | --- |",
    ]
    for row in tp["small_grid"]:
        lines.append(f"| --jobs {row['jobs']} | {row['runs']} | {row['wall_s']:.2f} |")
    lines += [
        "",
        f"Kernel share of one group's time: "
        f"{100 * res['throughput']['one_group_kernel_share']:.0f} %.",
        "",
        "| accuracy against full history | largest rel. diff of dQ | of car body acc. |",
        "| --- | --- | --- |",
    ]
    for name, row in res["accuracy"]["linear"].items():
        lines.append(f"| {name} | {row['dq_rel']:.1e} | {row['ac_rel']:.1e} |")
    lines += [
        "",
        "| stick–slip a_eff vs full | runs | max per run | mean abs |",
        "| --- | --- | --- | --- |",
    ]
    for name, row in res["accuracy"]["stick_slip_a_eff"].items():
        lines.append(
            f"| {name} | {row['runs']} | {row['max_abs_rel']:.1e} | {row['mean_abs_rel']:.1e} |"
        )
    for name, rows in res.get("convergence", {}).items():
        lines += [
            "",
            f"Convergence in dt, {name}, 80 km/h, 20 m, seed 3 (default method):",
            "",
            "| dt [s] | exact + exponential terms | fit error | a_eff [m/s²] | "
            "order z_c | order dQ | order a_eff |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for row in rows:
            orders = " | ".join(
                "–" if row.get(k) is None else f"{row[k]:.3f}"
                for k in ("order_zc", "order_dq", "order_a_eff")
            )
            lines.append(
                f"| {row['dt_s']:.4g} | {row['exact_steps']} + "
                f"{row['exponential_terms']} | {row['fit_error']:.1e} | "
                f"{row['a_eff_ms2']:.9f} | {orders} |"
            )
    vc = res.get("vehicle_convergence")
    if vc:
        steps = ", ".join(f"{dt:g}" for dt in vc["steps_s"])
        lines += [
            "",
            f"Vehicles through stick–slip, a_eff at dt = {steps} s (40 m from t = 0, seed 2):",
            "",
            "| vehicle | speed [km/h] | Fs [kN] | a_eff [m/s²] | differences [m/s²] | "
            "observed orders | slip events |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for row in vc["rows"]:
            diffs = ", ".join(f"{d:.1e}" for d in row["differences_ms2"])
            orders = ", ".join(f"{p:.2f}" for p in row["orders"])
            events = sorted(set(row["slip_events"]))
            lines.append(
                f"| {row['vehicle']} | {row['speed_kmh']:g} | {row['static_friction_kn']:g} | "
                f"{row['a_eff_ms2']:.9f} | {diffs} | {orders} | "
                f"{', '.join(map(str, events))} |"
            )
    if res.get("fastmath"):
        lines += [
            "",
            "| floating-point contract, one core, paper case at 120 km/h | lanes | "
            "steps | deterministic (default) ns per step·run | reassoc (per-lane sums) "
            "| reassoc / deterministic | same bits |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for row in res["fastmath"]:
            what = "one run, every series" if row["series"] else "sweep group"
            lines.append(
                f"| {row['method']}, {what} | {row['lanes']} | {row['steps']} | "
                f"{row['deterministic_ns_per_step_run']:.1f} | "
                f"{row['reassoc_ns_per_step_run']:.1f} | "
                f"{row['reassoc_over_deterministic']:.2f} | "
                f"{'yes' if row['same_bits'] else 'no'} |"
            )
    if res.get("laws"):
        lines += [
            "",
            "| law, Fig. 12 group shape, one core | speed | lanes | steps | "
            "ns per step·run | / constant |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for row in res["laws"]:
            lines.append(
                f"| {row['law']} | {row['speed_kmh']:g} km/h | {row['lanes']} | "
                f"{row['steps']} | {row['ns_per_step_run']:.1f} | "
                f"{row['over_constant']:.2f} |"
            )
    if res.get("pace"):
        pc = res["pace"]
        g = pc["group_shape"]
        lines += [
            "",
            f"Fig. 12 group shape (40 lanes, 500 m, 80 and 120 km/h: "
            f"{g['work_items']} work items) on a pool of threads:",
            "",
            "| threads | wall [s] | ns per step·run | of which kernel |",
            "| --- | --- | --- | --- |",
        ]
        for t in (1, 2):
            row = g[f"threads_{t}"]
            lines.append(
                f"| {t} | {row['wall_s']:.2f} | {row['ns_per_step_run']:.1f} | "
                f"{row['kernel_ns_per_step_run']:.1f} |"
            )
        lines += [
            "",
            f"Two threads over one: {g['two_over_one']:.2f}x.",
            "",
            "| `frictionride sweep`, whole command, default flags | warm [s] | first [s] |",
            "| --- | --- | --- |",
        ]
        for name, row in pc["commands"].items():
            lines.append(f"| {name} | {row['warm_s']:.1f} | {row['first_s']:.1f} |")
        lines += [
            "",
            "| time to accuracy, in this process | dt [s] | wall [s] | kernel share "
            "| optima (90 % CI) [kN] |",
            "| --- | --- | --- | --- | --- |",
        ]
        for name, row in pc["time_to_accuracy"].items():
            opt = "; ".join(
                f"{o['speed_kmh']:g} km/h {o['static_friction_opt_kn']:.2f} "
                f"({o['ci_kn'][0]:.2f}–{o['ci_kn'][1]:.2f})"
                for o in row["optima"]
            )
            lines.append(
                f"| {name} | {row['dt_s']:.3g} | {row['wall_s']:.1f} | "
                f"{100 * row['kernel_share']:.0f} % | {opt} |"
            )
    veh = res.get("vehicles")
    if veh is not None:
        lines += [
            "",
            f"| vehicle, {veh['lanes']} friction levels at 80 km/h, "
            f"{veh['distance_m']:g} m, one thread | wheels | ns per step·run | coupled "
            "pairs | dropped |",
            "| --- | --- | --- | --- | --- |",
        ]
        for name, row in veh["cases"].items():
            lines.append(
                f"| {name} | {row['wheels']} | {row['ns_per_step_run']:.0f} | "
                f"{row['coupled_pairs'] or '–'} | {row['dropped_pairs'] or '–'} |"
            )
        memory = veh.get("memory")
        if memory:
            lines += [
                "",
                "| one wagon work item (8 lanes), distance [m] | steps | peak allocated "
                "while it runs [MB] | of which its input profile [MB] |",
                "| --- | --- | --- | --- |",
            ]
            for distance, row in memory.items():
                lines.append(
                    f"| {distance} | {row['steps']} | {row['peak_mb']:.1f} | "
                    f"{row['profile_mb']:.1f} |"
                )
    trk = res.get("tracks")
    if trk is not None:
        lines += [
            "",
            f"| track, {trk['lanes']} friction levels at 80 km/h, {trk['distance_m']:g} m, "
            "one thread | ns per step·run | exponential terms | Green's function [s] |",
            "| --- | --- | --- | --- |",
        ]
        for name, row in trk["cases"].items():
            if "compute_s" in row:
                lines.append(f"| {name} | – | – | {row['compute_s']:.1f} |")
            else:
                lines.append(
                    f"| {name} | {row['ns_per_step_run']:.0f} | {row['exponential_terms']} | – |"
                )
    rf = res.get("roofline")
    if rf is not None:
        vec = rf["run_chunk_double_instructions"]
        peak = (
            f"{rf['peak_gflops_per_core']:.1f} GFLOP/s a core at {rf['cpu_mhz']:.0f} MHz without "
            f"contracted multiply-adds, so {100 * rf['fraction_of_peak']:.0f} % of it, and "
            f"{rf['ns_per_step_run_at_peak']:.1f} ns per step·run at the peak"
            if rf.get("peak_gflops_per_core")
            else "the peak unknown (no clock reported)"
        )
        lines += [
            "",
            f"Roofline of the history sum ({rf['lanes']} lanes, one thread): "
            f"{rf['ns_per_step_run']:.1f} ns per step·run; {rf['exponential_terms']} "
            f"exponential terms and {rf['exact_steps']} exact weights make "
            f"{rf['history_flops_per_step_run']} flops and {rf['history_bytes_per_step_run']} "
            f"bytes per step·run, {rf['history_gflops']:.1f} GFLOP/s; the machine's peak is "
            f"{peak}. The kernel's chunk compiles to {vec['ymm_packed']} packed 256-bit, "
            f"{vec['zmm_packed']} packed 512-bit, {vec['xmm_packed']} packed 128-bit and "
            f"{vec['scalar']} scalar double-precision arithmetic instructions.",
        ]
    vc = res.get("vehicle_compile")
    if vc is not None:
        lines += [
            "",
            f"The vehicle kernel's compilation (`frictionride simulate`, 5 m, an empty numba "
            f"cache shared by the two): the bogie {vc['bogie_cold_s']:.1f} s, then the wagon "
            f"{vc['wagon_cold_s']:.1f} s; loaded from the cache {vc['bogie_warm_s']:.1f} s "
            f"and {vc['wagon_warm_s']:.1f} s.",
        ]
    cw = res.get("cold_warm")
    if cw is None:
        return "\n".join(lines) + "\n"
    lines += [
        "",
        f"`frictionride simulate` (paper preset): cold {cw['cold_s']:.1f} s "
        f"(empty numba and Green's function caches), warm {cw['warm_s']:.1f} s.",
    ]
    return "\n".join(lines) + "\n"
