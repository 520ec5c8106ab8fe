# The HTML report (`make report`: snakemake --report): every figure (report() in figures.smk),
# every table as an HTML page, the thesis PDF, the run times per rule from the benchmark files
# and the provenance of the build, grouped per chapter. Captions: workflow/report/.


rule report_table:
    """A thesis table's CSV (the rows of its LaTeX table) as an HTML page of the report."""
    input:
        csv="thesis/generated/{chapter}/{name}.csv",
        code=["workflow/scripts/report/table_page.py", CODE_ANALYSIS],
    output:
        html=report(
            "report/tables/{chapter}/{name}.html",
            caption="../report/table.rst",
            category="{chapter}",
            subcategory="tables",
            labels={"table": "{name}"},
        ),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/report/tables/{chapter}/{name}.log",
    benchmark:
        "logs/benchmarks/report/tables/{chapter}/{name}.tsv"
    script:
        "../scripts/report/table_page.py"


rule report_runtimes:
    """Run times and peak memory per job and stage, from the benchmark files of the build."""
    input:
        # after every result, so that their benchmark files exist
        results=[chapter_targets(c) for c in (3, 4, 5, 6)],
        tables=report_tables(),
        code=["workflow/scripts/report/runtimes.py", CODE_ANALYSIS],
    output:
        html=report(
            "report/runtimes.html",
            caption="../report/runtimes.rst",
            category="build",
            labels={"page": "run times"},
        ),
    params:
        benchmarks="logs/benchmarks",
        rules=lambda wildcards: benchmark_rules(),
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/report/runtimes.log",
    benchmark:
        "logs/benchmarks/report/runtimes.tsv"
    script:
        "../scripts/report/runtimes.py"


rule report_provenance:
    """Git revision, package versions, config hashes and per-solution provenance."""
    input:
        results=[chapter_targets(c) for c in (3, 4, 5, 6)],
        code=["workflow/scripts/report/provenance.py", CODE_ANALYSIS],
    output:
        html=report(
            "report/provenance.html",
            caption="../report/provenance.rst",
            category="build",
            labels={"page": "provenance"},
        ),
    params:
        solutions="data/solutions",
    conda:
        "../envs/wbto.yaml"
    log:
        "logs/report/provenance.log",
    benchmark:
        "logs/benchmarks/report/provenance.tsv"
    script:
        "../scripts/report/provenance.py"


rule report_assets:
    """Everything the report shows (`make report` builds it, then runs snakemake --report);
    the thesis PDF only where latexmk is installed."""
    input:
        [chapter_targets(c) for c in (3, 4, 5, 6)],
        report_tables(),
        rules.report_runtimes.output.html,
        rules.report_provenance.output.html,
        [rules.thesis.output.pdf] if latexmk_available() else [],
