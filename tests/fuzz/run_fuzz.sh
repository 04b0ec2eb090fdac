#!/usr/bin/env bash
# Builds the libFuzzer target of the link protocol's parser with clang (address + undefined
# behaviour sanitizers) in build-fuzz/ and runs it for SECONDS (default 30) on a copy of the seed
# corpus (tests/fuzz/corpus/link_parser/, which is not modified). Fails on a crash, a leak or a
# broken invariant; the reproducer is left in build-fuzz/artifacts/.
#
#   bash tests/fuzz/run_fuzz.sh            # 30 s (CI: a short run)
#   bash tests/fuzz/run_fuzz.sh 3600       # on demand: an hour
#   JOBS=2 bash tests/fuzz/run_fuzz.sh 600 # build with 2 jobs (default 2)
#
# New inputs that found coverage are in build-fuzz/corpus/; add the interesting ones to the seed
# corpus by hand (or regenerate it: /usr/bin/python3 tests/fuzz/make_corpus.py).
set -euo pipefail

SECONDS_TO_RUN="${1:-30}"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD="${BUILD_DIR:-$ROOT/build-fuzz}"
JOBS="${JOBS:-2}"

for tool in clang clang++ cmake ninja; do
  if ! command -v "$tool" >/dev/null; then
    echo "run_fuzz.sh: $tool not found" \
         "(apt-get install -y clang libclang-rt-14-dev cmake ninja-build)" >&2
    exit 2
  fi
done

CC=clang CXX=clang++ cmake -S "$ROOT/tests/fuzz" -B "$BUILD" -G Ninja -DEXO_FUZZ=ON \
  -DEXO_WERROR=ON >/dev/null
ninja -C "$BUILD" -j "$JOBS" link_parser_fuzz

WORK="$BUILD/corpus/link_parser"
mkdir -p "$WORK" "$BUILD/artifacts"
cp -n "$ROOT/tests/fuzz/corpus/link_parser/"* "$WORK/"

echo "run_fuzz.sh: link_parser_fuzz for ${SECONDS_TO_RUN} s on $(ls "$WORK" | wc -l) inputs"
set +e
ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}" \
UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}" \
  "$BUILD/link_parser_fuzz" -max_total_time="$SECONDS_TO_RUN" -max_len=4096 -timeout=10 \
  -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/" "$WORK" 2>&1 | tee "$BUILD/fuzz.log"
status=${PIPESTATUS[0]}
set -e
if [ "$status" -ne 0 ]; then
  echo "run_fuzz.sh: link_parser_fuzz FAILED (exit $status); reproducer(s):" >&2
  ls -1 "$BUILD/artifacts/" >&2 || true
  exit 1
fi
echo "run_fuzz.sh: link_parser_fuzz passed"
