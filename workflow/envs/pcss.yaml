# The pcss environment for `snakemake --use-conda` (e.g. on a cluster without the project's .venv):
# Python 3.11 plus exactly the pins of environment.lock, and pcss itself.
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../environment.lock
      - -e ../..
