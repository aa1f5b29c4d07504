#!/usr/bin/env bash
# Idempotent bootstrap: creates .venv with the ROS 2 "kilted" PyPI wheels, the numeric and file
# dependencies, and this package (editable). Safe to run again: a stamp file records what was
# installed, and nothing is reinstalled while requirements.txt and setup.py are unchanged.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${RESILIENT_MAS_VENV:-$ROOT/.venv}"
PY="${PYTHON:-python3}"
STAMP="$VENV/.bootstrap-stamp"
want="$(cat "$ROOT/requirements.txt" "$ROOT/setup.py" "$ROOT/setup.cfg" | sha256sum | cut -d' ' -f1)"
if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$want" ]]; then
  exit 0
fi
if ! command -v "$PY" >/dev/null 2>&1; then
  echo "bootstrap: $PY not found; install Python 3.11 (with venv) first" >&2
  exit 1
fi
echo "bootstrap: creating/updating virtualenv in $VENV (this takes a few minutes once)" >&2
if [[ ! -x "$VENV/bin/python" ]]; then
  "$PY" -m venv "$VENV" || { echo "bootstrap: python3 -m venv failed (apt-get install python3-venv?)" >&2; exit 1; }
fi
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet -r "$ROOT/requirements.txt"
"$VENV/bin/python" -m pip install --quiet --no-deps -e "$ROOT"
echo "$want" > "$STAMP"
echo "bootstrap: done" >&2
