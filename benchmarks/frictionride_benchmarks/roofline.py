"""The roofline section: the kernel's history sum counted in flops and bytes per step and
run, against the machine's peak, and whether the compiled code is vector code."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from .common import PAPER_120, _lanes_timing

#: flops of one exponential term of the tail for one lane and step: the term's complex
#: recursion (t <- z t + entry: 4 multiplies, 3 adds) and its share of the sum (h += Re(r t):
#: 2 multiplies, 2 adds)
FLOPS_PER_TERM = 11
#: flops of one exact head weight for one lane and step (a multiply and an add)
FLOPS_PER_HEAD_WEIGHT = 2
#: peak double-precision flops per cycle and core without contracted multiply-adds (the
#: determinism contract forbids them): two 4-wide pipes on an AVX2 core, two 8-wide with
#: AVX-512
PEAK_FLOPS_PER_CYCLE = {"AVX-512": 16, "AVX2": 8, "AVX": 8}


def _cpu_mhz() -> float | None:
    """The first core's clock as the system reports it (``/proc/cpuinfo``; varies with load)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("cpu mhz"):
                return float(line.split(":", 1)[1])
    except (OSError, ValueError):
        pass
    return None


def _vector_instructions(asm: str) -> dict:
    """Double-precision arithmetic instructions of compiled code by width: packed on 512-,
    256- and 128-bit registers, and scalar."""
    arith = r"v?(?:add|sub|mul|div|fmadd\w*|fmsub\w*|fnmadd\w*|min|max)"
    counts = {"zmm_packed": 0, "ymm_packed": 0, "xmm_packed": 0, "scalar": 0}
    for line in asm.splitlines():
        text = line.strip()
        if re.match(arith + r"pd\s", text):
            width = "zmm" if "%zmm" in text else "ymm" if "%ymm" in text else "xmm"
            counts[f"{width}_packed"] += 1
        elif re.match(arith + r"sd\s", text):
            counts["scalar"] += 1
    return counts


#: run in a fresh process whose numba cache is empty: code loaded from the cache cannot be
#: inspected, so the kernel is compiled anew there and its assembly read
_ASM_SCRIPT = """
import json, sys
sys.path.insert(0, sys.argv[1])
from frictionride_benchmarks.common import PAPER_120, _lanes_timing
from frictionride_benchmarks.roofline import _vector_instructions
from frictionride import kernel
_lanes_timing({**PAPER_120, "run.distance_m": 5.0}, "recursive", 8, repeat=1)
asm = "\\n".join(kernel._run_chunk.inspect_asm().values())
print(json.dumps(_vector_instructions(asm)))
"""


def _compiled_vector_code() -> dict:
    """:func:`_vector_instructions` of the lanes kernel's chunk as numba compiles it here."""
    with tempfile.TemporaryDirectory() as empty:
        env = {**os.environ, "NUMBA_CACHE_DIR": empty, "FRICTIONRIDE_CACHE_DIR": empty}
        proc = subprocess.run(
            [sys.executable, "-c", _ASM_SCRIPT, str(Path(__file__).resolve().parent.parent)],
            capture_output=True,
            text=True,
            env=env,
            check=True,
        )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def roofline(quick):
    """ns per step and run of the lanes kernel at the Fig. 12 group's width (48 lanes, one
    thread), the history sum's flops and bytes per step and run from its exponential terms
    and exact head, the rate that makes, and the kernel's vector code."""
    import numba

    from .main import machine_record

    dist = 50.0 if quick else 200.0
    previous = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        seconds, lanes, steps, conv = _lanes_timing(
            {**PAPER_120, "run.distance_m": dist}, "recursive", 48
        )
    finally:
        numba.set_num_threads(previous)
    ns = seconds / (lanes * steps) * 1e9
    terms, head = int(conv.n_terms), int(conv.head.size)
    flops = FLOPS_PER_TERM * terms + FLOPS_PER_HEAD_WEIGHT * head
    # per lane and step: each term's state (real and imaginary) read and written, the head's
    # window of past forces read (the weights and poles are shared by the lanes)
    bytes_ = 2 * 2 * 8 * terms + 8 * head
    record = machine_record()
    isa = record["vector_isa"].split(":", 1)[0]
    mhz = _cpu_mhz()
    peak = PEAK_FLOPS_PER_CYCLE.get(isa, 4) * mhz / 1e3 if mhz else None  # GFLOP/s
    achieved = flops / ns  # GFLOP/s
    return {
        "ns_per_step_run": ns,
        "lanes": lanes,
        "steps": steps,
        "exponential_terms": terms,
        "exact_steps": head,
        "history_flops_per_step_run": flops,
        "history_bytes_per_step_run": bytes_,
        "history_gflops": achieved,
        "cpu_mhz": mhz,
        "peak_gflops_per_core": peak,
        "fraction_of_peak": achieved / peak if peak else None,
        "ns_per_step_run_at_peak": flops / peak if peak else None,
        "run_chunk_double_instructions": _compiled_vector_code(),
    }
