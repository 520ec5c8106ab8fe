"""Snakemake entry: the provenance page of the report (git revision, versions, config hashes)."""
from pathlib import Path

from wbto.analysis.io import log_of, logged
from wbto.analysis.report import provenance_page

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    Path(snakemake.output.html).write_text(  # noqa: F821
        provenance_page(".", snakemake.params.solutions))  # noqa: F821
