"""Export formats of wbto.results: CSV against Parquet, size and read/write time per table.

    python benchmarks/bench_export.py EXPORT_DIR [--out benchmarks/export.csv]

EXPORT_DIR holds a `wbto.results.export(..., validation_runs=True)` of a build (CSV). Every
simulation table is read back, written as CSV and as Parquet (needs pyarrow, which the project
does not install: run this in a venv of its own with pandas and pyarrow), both read back; one row
per table with the sizes and times, then the medians of the ratios on stdout. Measured
2026-12-18 (benchmarks/export.csv: the 12 simulation tables of the CI profile, 4291 rows x
117-122 columns; pyarrow 26.0.1, pandas 3.1.2; another job on the second core): Parquet is 1.8x
smaller (median 3.7 MB against 6.6 MB), reads 2.5x and writes 20x faster. pyarrow's installed size
is 170 MB, so the project exports CSV only (a full build's 48 simulations: about 320 MB of CSV).
"""
import argparse
import glob
import os
import statistics
import time

import pandas as pd


def timed(fn):
    start = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - start


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("export_dir")
    ap.add_argument("--out", default="benchmarks/export.csv")
    args = ap.parse_args()
    files = sorted(f for f in glob.glob(os.path.join(args.export_dir, "validation/*/*/*/*.csv"))
                   if not f.endswith(".units.csv"))
    rows = []
    for path in files:
        frame, read_csv = timed(lambda: pd.read_csv(path, index_col="t"))
        csv_path, pq_path = "/tmp/bench_export.csv", "/tmp/bench_export.parquet"
        _, write_csv = timed(lambda: frame.to_csv(csv_path, float_format="%.10g"))
        _, write_pq = timed(lambda: frame.to_parquet(pq_path))
        _, read_pq = timed(lambda: pd.read_parquet(pq_path))
        rows.append({"table": os.path.relpath(path, args.export_dir), "rows": len(frame),
                     "columns": frame.shape[1], "csv_bytes": os.path.getsize(csv_path),
                     "parquet_bytes": os.path.getsize(pq_path), "csv_read_s": read_csv,
                     "parquet_read_s": read_pq, "csv_write_s": write_csv,
                     "parquet_write_s": write_pq})
    table = pd.DataFrame(rows)
    table.to_csv(args.out, index=False, float_format="%.4g")
    for what in ("bytes", "read_s", "write_s"):
        ratio = statistics.median(table[f"csv_{what}"] / table[f"parquet_{what}"])
        print(f"{what}: median CSV / Parquet = {ratio:.1f}")


if __name__ == "__main__":
    main()
