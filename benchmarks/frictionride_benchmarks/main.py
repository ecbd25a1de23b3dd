"""The sections in their order, the machine record, and the command line."""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import frictionride

from .accuracy import accuracy
from .cold_warm import cold_warm, vehicle_compile
from .common import HERE
from .convergence import convergence, vehicle_convergence
from .fastmath import fastmath
from .growth import growth
from .laws import laws
from .pace import pace
from .per_step import per_step
from .report import markdown
from .roofline import roofline
from .sweep_kernel import sweep_kernel
from .throughput import throughput
from .tracks import tracks
from .vehicles import vehicles

SECTIONS = {
    "per_step": per_step,
    "sweep_kernel": sweep_kernel,
    "fastmath": fastmath,
    "laws": laws,
    "growth": growth,
    "accuracy": accuracy,
    "convergence": convergence,
    "vehicle_convergence": vehicle_convergence,
    "throughput": throughput,
    "pace": pace,
    "vehicles": vehicles,
    "tracks": tracks,
    "roofline": roofline,
    "vehicle_compile": vehicle_compile,
}


def _cpu_model() -> str:
    """The CPU's model name as the system reports it (``/proc/cpuinfo`` on Linux)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_record() -> dict:
    """When and on what the harness ran: the date (UTC), the CPU model, and the widest vectors
    of doubles LLVM may use on this CPU (numba compiles for the host, so these are the
    kernel's). The timings mean little without them: the shared machine's speed varies."""
    import datetime

    import llvmlite.binding as llvm

    features = {name for name, on in llvm.get_host_cpu_features().items() if on}
    if "avx512f" in features:
        isa, bits = "AVX-512", 512
    elif "avx2" in features or "avx" in features:
        isa, bits = "AVX2" if "avx2" in features else "AVX", 256
    else:
        isa, bits = "SSE2 or other", 128
    return {
        "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
        "cpu_model": _cpu_model(),
        "llvm_cpu": llvm.get_host_cpu_name(),
        "vector_width_bits": bits,
        "vector_isa": f"{isa}: {bits}-bit vectors, {bits // 64} doubles a vector "
        f"(LLVM target {llvm.get_host_cpu_name()}"
        f"{', FMA' if 'fma' in features else ''})",
    }


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="frictionride benchmark harness: speed and accuracy, measured side by side"
    )
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    ap.add_argument("--out", default=str(HERE), help="folder for results.json and results.md")
    ap.add_argument(
        "--only",
        metavar="SECTION",
        help="run one section and print its JSON "
        "(per_step, sweep_kernel, fastmath, laws, growth, accuracy, convergence, "
        "vehicle_convergence, throughput, pace, vehicles, tracks, roofline, vehicle_compile); "
        "nothing is written",
    )
    args = ap.parse_args(argv)
    if args.only:
        print(json.dumps(SECTIONS[args.only](args.quick), indent=2))
        return
    res = {
        "version": frictionride.__version__,
        "quick": args.quick,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}",
        **machine_record(),
    }
    for name, fn in SECTIONS.items():
        t0 = time.perf_counter()
        res[name] = fn(args.quick)
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    res["cold_warm"] = cold_warm()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=2))
    (out / "results.md").write_text(markdown(res))
    print(markdown(res))
