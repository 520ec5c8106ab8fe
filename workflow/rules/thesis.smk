# The thesis PDF. latexmk is installed by the Makefile (`make`); without it this rule fails with
# one clear message while every figure and table can still be built (`snakemake results`).


rule thesis:
    """Build thesis/build/thesis.pdf with latexmk from the sources and the generated files."""
    input:
        tex="thesis/thesis.tex",
        chapters=expand(
            "thesis/chapters/{name}.tex",
            name=sorted(glob_wildcards("thesis/chapters/{name}.tex").name),
        ),
        generated=[
            chapter_targets(3),
            chapter_targets(4),
            chapter_targets(5),
            chapter_targets(6),
        ],
    output:
        pdf=report(
            "thesis/build/thesis.pdf",
            caption="../report/thesis.rst",
            category="thesis",
            labels={"document": "thesis.pdf"},
        ),
    params:
        latexmk="latexmk -pdf -interaction=nonstopmode -halt-on-error -file-line-error",
        outdir="build",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/thesis/thesis.log",
    benchmark:
        "logs/benchmarks/thesis/thesis.tsv"
    resources:  # SLURM; sized in workflow/profiles/slurm/config.yaml
        runtime=10,  # min (largest run: latexmk, under a minute)
        mem_mb=1000,  # MB (peak RSS: 59 MB)
    shell:
        """
        if ! command -v latexmk >/dev/null 2>&1; then
            echo "wbto: latexmk is not installed, so thesis/build/thesis.pdf cannot be built." \
                 "Run 'make' as root (installs latexmk + TeX Live) or install latexmk; the" \
                 "figures and tables build without it: snakemake --cores 2 results" | tee {log} >&2
            exit 1
        fi
        # reproducible output: the date of the last commit (or 0) instead of the build time
        export SOURCE_DATE_EPOCH="$(git log -1 --format=%ct 2>/dev/null || echo 0)"
        export FORCE_SOURCE_DATE=1
        cd thesis && {params.latexmk} -outdir={params.outdir} thesis.tex > ../{log} 2>&1 \
            || {{ echo "wbto: latexmk failed, see {log}" >&2; tail -n 30 ../{log} >&2; exit 1; }}
        """
