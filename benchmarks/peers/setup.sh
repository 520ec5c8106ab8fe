#!/usr/bin/env bash
# Peer virtual environment for benchmarks/peers/*: Crocoddyl + mim-solvers (CSQP) on pin 4.0.0.
#
# Separate from the project's .venv on purpose: the crocoddyl 3.2.1 wheels are built against
# pin 4.0.0 and are binary-incompatible with pin 4.1.0 (the project's pin); mixing them gives
# wrong dynamics. NEVER install crocoddyl or pin 4.0.0 into /work/main/.venv.
#
# Usage: bash benchmarks/peers/setup.sh      (idempotent: re-running only checks the pins)
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$HERE/.venv"
PYTHON="${PYTHON:-python3.11}"
if ! command -v "$PYTHON" >/dev/null 2>&1; then
    PYTHON="$ROOT/.venv/bin/python"   # the project's interpreter (3.11), only to create the venv
fi
# the versions this benchmark was measured with (pin, crocoddyl, mim-solvers as the issue asks;
# the others are what pip resolved with them, pinned)
PINS=(
    "pin==4.0.0"
    "crocoddyl==3.2.1"
    "mim-solvers==0.3.0"
    "example-robot-data==5.0.0"
    "proxsuite==0.8.0"
    "numpy==2.4.6"
    "scipy==1.17.1"
    "pyyaml==6.0.4"
    "jsonschema==4.26.0"
)
if [ ! -x "$VENV/bin/python" ]; then
    echo "[peers] creating $VENV"
    "$PYTHON" -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
fi
echo "[peers] installing ${PINS[*]}"
"$VENV/bin/python" -m pip install --quiet "${PINS[@]}"
# wbto itself, its Python sources only, by a path file: the peer scripts import wbto's problem
# builders (the model is then built by pin 4.0.0). Not `pip install -e`: that would build wbto's
# compiled core, whose Pinocchio must be the one that runs it (never pin 4.0.0 here), and its
# dependencies would pull pin 4.1.0.
echo "[peers] making wbto's sources importable (src/ on the path, no compiled core) from $ROOT"
SITE="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
echo "$ROOT/src" > "$SITE/wbto-src.pth"
echo "[peers] installed:"
"$VENV/bin/python" -m pip list --format=freeze 2>/dev/null \
    | grep -iE '^(pin|libpinocchio|crocoddyl|mim-solvers|mim_solvers|example-robot-data|example_robot_data|proxsuite|numpy|scipy|pyyaml|jsonschema|eigenpy|coal|libcoal)[=@ ]' || true
"$VENV/bin/python" - <<'PY'
import pinocchio, crocoddyl, mim_solvers
print(f"[peers] import check: pinocchio {pinocchio.__version__}, crocoddyl "
      f"{getattr(crocoddyl, '__version__', '?')}, mim_solvers OK")
assert pinocchio.__version__.startswith("4.0."), pinocchio.__version__
PY
