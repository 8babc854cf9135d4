#!/usr/bin/env bash
# Quick start, command 2: set up (Mesa EGL, .venv with the test extras) and run the checks:
# ruff, then pytest. Extra arguments go to pytest. An empty test selection is not a failure.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh" test
cd "$root"
.venv/bin/ruff check src tests benchmarks scripts
set +e
.venv/bin/python -m pytest "$@"
rc=$?
set -e
if [ "$rc" = 5 ]; then  # pytest: no tests collected
  echo "pytest collected no tests for this selection"
  exit 0
fi
exit "$rc"
