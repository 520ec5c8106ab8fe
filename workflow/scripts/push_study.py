"""Snakemake entry: the largest survived push -> data/pushes/.../{controller}.json."""
from wbto.analysis.io import log_of, logged
from wbto.pipeline import push

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    push.run(
        snakemake.input.npz,
        snakemake.input.json,
        snakemake.input.robot,
        snakemake.input.controller,
        snakemake.output.json,
        dict(snakemake.params.study),
        sim_cfg_path=snakemake.input.simulation,
        timing_json=snakemake.params.timing,
    )
