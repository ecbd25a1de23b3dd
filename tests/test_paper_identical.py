"""The paper's vehicle (layout eighth) gives the same bits as before vehicles with several
wheels were added: tests/data/paper_reference.json holds what commit 75e4621 gave for five
runs (every number of the summary as a hex float, and a SHA-256 of every series column),
written by running that commit's ``simulate`` on the cases below in a fresh process with an
empty cache. A change to the eighth's kernel, its inputs (the profile's length, the Green's
function, the convolution) or its metrics that moves any bit fails here.

The runs are made the same way, in a subprocess with an empty cache: the recursive tail's
fit goes through OpenBLAS, whose bits depend on its thread count (README, "Performance"),
and a fit cached by another test's process could differ in its last bits."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).parent
REFERENCE = json.loads((HERE / "data" / "paper_reference.json").read_text())

_RUN = r"""
import hashlib, json, sys
import numpy as np
from frictionride.simulation import simulate

out = []
for overrides in json.loads(sys.argv[1]):
    run = simulate("paper", overrides, series=True)
    summary = {k: float(v).hex() for k, v in run.summary.items()
               if isinstance(v, (int, float)) and not isinstance(v, bool)}
    series = {c: hashlib.sha256(np.ascontiguousarray(run.series[c].to_numpy(dtype=float))
                                .tobytes()).hexdigest() for c in run.series.columns}
    out.append({"summary": summary, "series_sha256": series})
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def now(tmp_path_factory):
    env = {
        **__import__("os").environ,
        "FRICTIONRIDE_CACHE_DIR": str(tmp_path_factory.mktemp("fresh_cache")),
    }
    cases = json.dumps([c["overrides"] for c in REFERENCE["cases"]])
    done = subprocess.run(
        [sys.executable, "-c", _RUN, cases], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "index", range(len(REFERENCE["cases"])), ids=lambda i: str(REFERENCE["cases"][i]["overrides"])
)
def test_paper_vehicle_bit_identical_to_before(now, index):
    before, after = REFERENCE["cases"][index], now[index]
    moved = {
        key: (float.fromhex(hexed), float.fromhex(after["summary"][key]))
        for key, hexed in before["summary"].items()
        if after["summary"][key] != hexed
    }
    assert not moved, f"summary values moved from {REFERENCE['commit']}: {moved}"
    changed = [
        c for c, digest in before["series_sha256"].items() if after["series_sha256"][c] != digest
    ]
    assert not changed, f"series columns changed from {REFERENCE['commit']}: {changed}"
