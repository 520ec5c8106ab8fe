"""Snakemake entry: build data/problems/{robot}/{experiment}.json."""
from wbto.analysis.io import log_of, logged
from wbto.pipeline import generate

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    generate.run(
        snakemake.params.project_cfg,
        snakemake.input.robot,
        snakemake.input.experiment,
        snakemake.output.json,
        point=snakemake.params.point,
    )
