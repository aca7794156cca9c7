# Sourced by scripts/test-sanitizers, scripts/test-fuzz and bench/fuzz: configures an instrumented
# build folder with clang-14 and Ninja (clang builds this project about twice as fast as gcc at
# -O1, and libFuzzer needs it anyway). RelWithDebInfo at -O1 with line tables; no benchmarks, no jar.
#   instrumented_configure address   build-asan/: ASan + UBSan + libFuzzer coverage
#                                    (TORQUELAB_FUZZ=ON): the whole test suite and the fuzz targets
#                                    share this one build
#   instrumented_configure thread    build-tsan/: TSan, only the test folders whose suites run
#                                    threads or processes (TORQUELAB_TEST_DIRS)
# Prints the folder's name; the configure log is DIR/configure.log.
instrumented_dir() {
  case "$1" in
    address) echo build-asan ;;
    thread) echo build-tsan ;;
    *) echo "instrumented build '$1': expected address or thread" >&2; return 2 ;;
  esac
}

instrumented_configure() {
  local kind=$1 dir args
  dir=$(instrumented_dir "$kind") || return 2
  args=(-G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14
        -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG"
        -DTORQUELAB_BUILD_BENCH=OFF -DTORQUELAB_BUILD_JAR=OFF)
  case "$kind" in
    address) args+=(-DTORQUELAB_FUZZ=ON) ;;
    thread) args+=(-DTORQUELAB_SANITIZE=thread "-DTORQUELAB_TEST_DIRS=supervisor;hal;can;tools") ;;
  esac
  # A folder configured by an older script (another generator or compiler) starts again.
  if [ -f "$dir/CMakeCache.txt" ] && ! grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$' "$dir/CMakeCache.txt"; then
    rm -rf "$dir"
  fi
  mkdir -p "$dir"
  cmake -S . -B "$dir" "${args[@]}" >"$dir/configure.log" 2>&1 || { cat "$dir/configure.log" >&2; return 1; }
}
