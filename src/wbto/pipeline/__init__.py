"""Pipeline stages: one function per Snakemake rule (file in -> file out)."""
