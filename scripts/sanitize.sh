#!/usr/bin/env bash
# Builds the plugin, its C++ tests and its Python module with AddressSanitizer and UndefinedBehaviorSanitizer into
# build-asan/ (or $BUILD_DIR), then runs the C++ tests (GoogleTest on Reference and CPU, serialization) and the
# Python tests (pytest under Debian's python3 with libasan and libubsan preloaded), and the fuzzer for a while.
# Any sanitizer report fails the run (halt_on_error, UBSan's -fno-sanitize-recover).
#
#     bash scripts/sanitize.sh            # everything (a second full build and the whole suite: docs/validation.md)
#     bash scripts/sanitize.sh cpp        # the C++ tests only
#
# Leak detection is off: the Python interpreter and OpenMM's plugin registry keep their allocations to the end.
# Not in CI: it needs a second full build.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-asan}
WHAT=${1:-all}
FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPython3_EXECUTABLE=/usr/bin/python3 \
    -DCMAKE_CXX_FLAGS="$FLAGS" -DCMAKE_C_FLAGS="$FLAGS" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_MODULE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
cmake --build "$BUILD_DIR" -j"${JOBS:-2}"

export ASAN_OPTIONS=detect_leaks=0:halt_on_error=1:abort_on_error=1:detect_odr_violation=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
cd "$BUILD_DIR"
echo "== C++ tests (GoogleTest, serialization) =="
ctest -j"${JOBS:-2}" --output-on-failure --timeout 1800 -R '^(Reference|CPU|Serialization)\.'
if [ "$WHAT" = "cpp" ]; then exit 0; fi

# The Python tests: the interpreter is not instrumented, so the runtimes are preloaded into it.
PRELOAD="$(gcc -print-file-name=libasan.so):$(gcc -print-file-name=libubsan.so)"
echo "== Python tests (LD_PRELOAD=$PRELOAD) =="
LD_PRELOAD="$PRELOAD" ctest -j"${JOBS:-2}" --output-on-failure --timeout 3600 -R '^python\.'
echo "== fuzz: 1000 corruptions under the sanitizers =="
LD_PRELOAD="$PRELOAD" PYTHONPATH="$PWD/lib/python3/dist-packages" /usr/bin/python3 ../scripts/fuzz.py --cases 1000 \
    --seed 50000 --timeout 600 --show 0
echo "sanitize.sh: clean"
