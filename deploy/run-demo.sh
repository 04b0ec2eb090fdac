#!/usr/bin/env bash
# Installs what the project needs, builds it, and runs the whole simulated stack on this host
# for a few seconds, printing a summary of what happened.
#   bash deploy/run-demo.sh [SECONDS] [MANIFEST]      (as root on Debian 12)
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build build -j "${EXO_JOBS:-2}"
seconds=${1:-5}
manifest=${2:-deploy/sim-knee.yaml}
exec build/bin/exoctl run "$manifest" --duration "$seconds" --report build/last-run.json
