# Software of every rule: Python 3.11 and the wbto package with the pinned versions of
# constraints.txt. The default (`make`) uses the project's .venv instead; this file lets
# `snakemake --sdm conda` rebuild the same environment. Paths are relative to this file.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - -c ../../constraints.txt
      - -e ../..
