#!/usr/bin/env bash
# The test command of README.md: installs what the tests need when it is missing (ngspice, the Python
# packages of tests/requirements.txt), then runs the workspace's tests in release mode. Extra
# arguments go to `cargo test` (for example `bash tests/run.sh -p emt-core`).
set -euo pipefail
cd "$(dirname "$0")/.."
export DEBIAN_FRONTEND=noninteractive

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; elif command -v sudo >/dev/null 2>&1; then sudo "$@"; else
    echo "tests/run.sh: '$*' needs root; install ngspice by hand (apt-get install ngspice)" >&2
    return 1
  fi
}

if ! command -v ngspice >/dev/null 2>&1; then
  echo "tests/run.sh: installing ngspice" >&2
  as_root apt-get update -qq
  as_root apt-get install -y -qq ngspice >/dev/null
fi
# The import names of tests/requirements.txt, in its order.
if ! python3 -c "import numpy, comtrade, control, scipy" >/dev/null 2>&1; then
  echo "tests/run.sh: installing the Python packages of tests/requirements.txt" >&2
  python3 -m pip install -q -r tests/requirements.txt
fi
exec cargo test --workspace --release "$@"
