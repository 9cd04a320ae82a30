#!/usr/bin/env bash
# The test command behind `make test`: ruff (as a test) and pytest over tests/, in the
# project's environment. Extra arguments go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source env.sh
export PYTHONUNBUFFERED=1
exec python -m pytest tests -q "$@"
