"""Snakemake entry: the feasibility boundary of one robot's sweep (a march or a bisection) ->
data/sweeps/{robot}/{experiment}_boundary.json (wbto.pipeline.boundary)."""
from wbto.analysis.io import log_of, logged
from wbto.pipeline import boundary

smk = snakemake  # noqa: F821 (injected by Snakemake)
with logged(log_of(smk)):
    boundary.run(
        smk.input.robot, smk.input.experiment, smk.input.solver, smk.input.penalty,
        smk.params.spec,
        list(zip(smk.input.arrays, smk.input.solutions)), list(smk.input.problems),
        smk.output.json, smk.output.solves,
        tolerance=smk.params.tolerance, max_solves=smk.params.max_solves,
        method=smk.params.method,
        timing_json=smk.params.timing, timing_dir=smk.params.timing_dir,
        violation_tolerance=smk.params.violation_tolerance,
        origin=(list(zip(smk.input.origin_npz, smk.input.origin_json,
                         smk.input.origin_problem)) or [None])[0],
    )
