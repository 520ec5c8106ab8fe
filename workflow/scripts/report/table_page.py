"""Snakemake entry: a thesis table's CSV -> its HTML page in the report."""
from pathlib import Path

from wbto.analysis.io import log_of, logged
from wbto.analysis.report import table_page

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    w = snakemake.wildcards  # noqa: F821
    Path(snakemake.output.html).write_text(  # noqa: F821
        table_page(snakemake.input.csv, f"{w.chapter}: {w.name}"))  # noqa: F821
