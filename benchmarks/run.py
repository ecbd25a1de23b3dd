"""frictionride benchmark harness: speed and accuracy of the convolution methods, measured
side by side in one process.

    python benchmarks/run.py            # full: a few minutes on 2 cores
    python benchmarks/run.py --quick    # smaller sizes, about a minute

Writes ``benchmarks/results.json`` and ``benchmarks/results.md`` (or ``--out DIR``). Every
timing is taken after a warm-up call, so compilation is never timed, except in the cold
start section, which measures it on purpose. It reports; it never passes or fails.
"""

import sys
from pathlib import Path

# the harness is a package beside this script, one module per section
sys.path.insert(0, str(Path(__file__).resolve().parent))

from frictionride_benchmarks.main import SECTIONS, machine_record, main  # noqa: E402, F401
from frictionride_benchmarks.report import markdown  # noqa: E402, F401

if __name__ == "__main__":
    main()
