#!/usr/bin/env bash
# The test command behind `make test`: ruff (as a test) and pytest over tests/, in the
# project's environment, on every core (pytest-xdist: TEST_WORKERS workers, default one
# per core; a test file stays on one worker, the longest files first (tests/conftest.py);
# the 20 slowest tests and the 10 slowest files listed at the end).
# Extra arguments go to pytest (-n 0: one process); a path among them (a file, a folder,
# file::test) is what runs instead of the whole of tests/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source env.sh
export PYTHONUNBUFFERED=1
where=(tests)
for arg in "$@"; do
    if [[ "$arg" != -* && -e "${arg%%::*}" ]]; then where=(); fi
done
exec python -m pytest "${where[@]}" -q -n "${TEST_WORKERS:-auto}" --dist loadfile \
    --no-loadscope-reorder --durations=20 "$@"
