"""Snakemake entry: the run-time page of the report, from the benchmark files."""
from pathlib import Path

from wbto.analysis.io import log_of, logged
from wbto.analysis.report import runtimes_page

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    Path(snakemake.output.html).write_text(  # noqa: F821
        runtimes_page(snakemake.params.benchmarks, snakemake.params.rules))  # noqa: F821
