"""Snakemake entry: solve a problem -> data/solutions/{robot}/{experiment}/{solver}.npz/.json."""
from wbto.analysis.io import log_of, logged
from wbto.pipeline import solve


def as_list(files):
    """A named input as a list (Snakemake gives one file as a string)."""
    return [files] if isinstance(files, str) else list(files)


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
        # continuation along a sweep (mode constrained on a sweep point): nearest first
        warm_start_neighbours=list(zip(
            as_list(snakemake.input.get("neighbour_npz", [])),
            as_list(snakemake.input.get("neighbour_json", [])),
            as_list(snakemake.input.get("neighbour_problem", [])))) or None,
        # a sequence point's first start: its experiment's constrained plan (no added limits)
        warm_start_experiment=(
            (as_list(snakemake.input.experiment_npz)[0],
             as_list(snakemake.input.experiment_json)[0],
             as_list(snakemake.input.experiment_problem)[0])
            if snakemake.input.get("experiment_npz") else None),
    )
