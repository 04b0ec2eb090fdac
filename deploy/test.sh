#!/usr/bin/env bash
# Installs what the project needs, builds everything with warnings as errors, and runs every
# test: unit tests, the integration tests over real processes, and the same unit tests again in
# an address+undefined-behaviour sanitizer build.
#   bash deploy/test.sh            (as root on Debian 12)
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
jobs=${EXO_JOBS:-2}

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DEXO_WERROR=ON
cmake --build build -j "$jobs"
(cd build && ctest --output-on-failure -j "$jobs" -L unit)
# The integration tests hold a resource lock on the 1 kHz stack: they run one at a time.
(cd build && ctest --output-on-failure -j "$jobs" -L integration)

# The link protocol's parser under libFuzzer, briefly (longer on demand: tests/fuzz/run_fuzz.sh 3600).
bash tests/fuzz/run_fuzz.sh 30

cmake -S . -B build-sanitize -G Ninja -DCMAKE_BUILD_TYPE=Debug -DEXO_WERROR=ON -DEXO_SANITIZE=ON \
  -DEXO_BUILD_BENCHMARKS=OFF
cmake --build build-sanitize -j "$jobs"
# Fast DDS 2.9 itself deletes an RTPSWriter through a base of another size (ASan new-delete-type-mismatch
# inside libfastrtps, ~RTPSWriter): not ours, so that one check is off.
(cd build-sanitize && ASAN_OPTIONS=new_delete_type_mismatch=0 ctest --output-on-failure -j "$jobs" -L unit)
