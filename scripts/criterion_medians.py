#!/usr/bin/env python3
"""Prints the median time per iteration of every criterion benchmark under target/criterion
whose id contains each argument (all of them when none): one line per benchmark, in µs.

Criterion's console line gives a confidence interval of the mean slope; BENCHMARKS.md quotes
medians, which a shared, noisy machine moves less. Usage: scripts/criterion_medians.py [FILTER...]
"""

import json
import pathlib
import sys


def main(filters):
    root = pathlib.Path(__file__).resolve().parent.parent / "target" / "criterion"
    rows = []
    for estimates in root.glob("**/new/estimates.json"):
        bench = estimates.parent.parent
        meta = json.loads((bench / "new" / "benchmark.json").read_text())
        full_id = meta.get("full_id", str(bench.relative_to(root)))
        if all(f in full_id for f in filters):
            median_ns = json.loads(estimates.read_text())["median"]["point_estimate"]
            rows.append((full_id, median_ns / 1000.0))
    for full_id, median_us in sorted(rows):
        print(f"{median_us:10.2f} µs  {full_id}")


if __name__ == "__main__":
    main(sys.argv[1:])
