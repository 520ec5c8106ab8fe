#!/usr/bin/env bash
# `make check`: rebuild the CI profile (configs/ci/) in build/ci/ and check plans, figure
# numbers (tests/expected/), figure images (tests/baselines/) and the thesis (with and without
# RH5). `--update` rewrites tests/expected/ and tests/baselines/ after an intended change.
# Details: workflow/ci/check.py.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
exec "${PYTHON:-.venv/bin/python}" workflow/ci/check.py "$@"
