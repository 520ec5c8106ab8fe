"""Snakemake entry: Newton-Euler check of a solution in MuJoCo -> data/checks/.../{solver}.json.

A failing check writes its JSON, then exits with one line (no traceback); Snakemake then
removes the output and reports the rule as failed.
"""
import sys

from wbto.analysis.io import log_of, logged
from wbto.pipeline import check

log = log_of(snakemake)  # noqa: F821 (injected by Snakemake)
with logged(log):
    result = check.run(
        snakemake.input.npz,  # noqa: F821
        snakemake.input.json,  # noqa: F821
        snakemake.input.robot,  # noqa: F821
        snakemake.output.json,  # noqa: F821
        snakemake.input.simulation,  # noqa: F821
    )
message = check.failure_message(result)
if message:
    if log:
        with open(log, "a") as handle:
            handle.write(message + "\n")
    sys.exit(message)
