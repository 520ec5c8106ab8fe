"""Snakemake entry: track a solution in MuJoCo -> data/validation/.../{controller}.npz/.json."""
from wbto.analysis.io import log_of, logged
from wbto.pipeline import simulate

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    simulate.run(
        snakemake.input.npz,
        snakemake.input.json,
        snakemake.input.robot,
        snakemake.input.controller,
        snakemake.output.npz,
        snakemake.output.json,
        sim_cfg_path=snakemake.input.simulation,
        timing_json=snakemake.params.timing,
    )
