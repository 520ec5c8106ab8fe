"""Snakemake entry: solve a problem -> data/solutions/{robot}/{experiment}/{solver}.npz/.json."""
from wbto.analysis.io import log_of, logged
from wbto.pipeline import solve

with logged(log_of(snakemake)):  # noqa: F821 (injected by Snakemake)
    solve.run(
        snakemake.input.problem,
        snakemake.input.solver,
        snakemake.output.npz,
        snakemake.output.json,
        warm_start_cfg_path=snakemake.input.warm_start,
        warm_start_solution=(
            (snakemake.input.warm_npz, snakemake.input.warm_json)
            if snakemake.input.get("warm_npz") else None),
        timing_json=snakemake.params.timing,
    )
