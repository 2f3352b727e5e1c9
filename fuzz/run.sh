#!/usr/bin/env bash
# Runs the fuzz targets with their limits (fuzz/README.md). Needs the nightly toolchain and
# cargo-fuzz.
#
#   fuzz/run.sh TARGET SECONDS [CORPUS]   one target for SECONDS (CORPUS: where new inputs go,
#                                         default fuzz/corpus/TARGET), seeds from fuzz/seeds/TARGET
#   fuzz/run.sh --smoke [SECONDS]         CI: build every target, then run each for SECONDS
#                                         (default 30) on a copy of its seeds, FUZZ_JOBS at a
#                                         time (default 2); fails when any target finds something
#   FUZZ_TARGET_DIR=DIR                   build there instead of fuzz/target (--smoke:
#                                         fuzz/target/smoke)
#   FUZZ_FORK=1                           libFuzzer's fork mode: a time-out or memory-limit hit
#                                         is written to artifacts/ and the run goes on (crashes
#                                         still end it); for long runs on a loaded machine, where
#                                         a starved nice-19 process can pass 10 s on an input
#                                         that takes 0.1 s alone. Rerun each artifact alone.
#   FUZZ_SMOKE_INSTRUMENT=all             --smoke: build the dependencies as the campaign does
#                                         (default: smoke-rustc.sh's quicker build)
#
# Limits per target: -max_len is the largest input the target is given; -rss_limit_mb and
# -malloc_limit_mb are 64 x max_len + 64 MiB; -timeout=10 s per input. Findings go to
# fuzz/artifacts/TARGET/. FUZZ_BUILD_FLAGS adds cargo-fuzz build flags (default: release, no
# sanitizer: the limits measure the program's own memory, which AddressSanitizer's shadow and
# quarantine would swamp; `FUZZ_BUILD_FLAGS="-s address"` for an ASan run without them).
set -euo pipefail
cd "$(dirname "$0")"

# target max_len dictionary
TARGETS=(
  "ptx_read      16384  ptx.dict"
  "mesh_load     65536  mesh.dict"
  "bake_model    16384  bake.dict"
  "faces_dir     16384  faces.dict"
  "views_json    16384  views.dict"
  "verify_outdir 65536  outdir.dict"
  "convert       65536  convert.dict"
)
BUILD_FLAGS=(-O -s none --codegen-units 16 ${FUZZ_BUILD_FLAGS:-})
# The smoke builds apart from the campaign's fuzz/target: its dependencies are built otherwise
# (below), and sharing a target dir would rebuild one for the other each time.
[ "${1:-}" != "--smoke" ] || FUZZ_TARGET_DIR=${FUZZ_TARGET_DIR:-target/smoke}
# FUZZ_TARGET_DIR: build somewhere else than fuzz/target (a fresh build, say).
TARGET_DIR=${FUZZ_TARGET_DIR:-target}
[ -z "${FUZZ_TARGET_DIR:-}" ] || BUILD_FLAGS+=(--target-dir "$FUZZ_TARGET_DIR")
BIN_DIR=$TARGET_DIR/x86_64-unknown-linux-gnu/release

spec() {
  local t=$1 line
  for line in "${TARGETS[@]}"; do
    set -- $line
    if [ "$1" = "$t" ]; then echo "$2 $3"; return; fi
  done
  echo "unknown target $t (one of: $(printf '%s ' "${TARGETS[@]%% *}"))" >&2
  exit 2
}

# run TARGET SECONDS CORPUS [LOG]: one libFuzzer run; its exit status.
run() {
  local t=$1 secs=$2 corpus=$3
  read -r max dict < <(spec "$t")
  local limit=$(( 64 * max / 1048576 + 64 ))
  # The smoke's unoptimised binary is itself tens of MB of resident text (the campaign's is a
  # third of that): that is not the input's memory, so the smoke's RSS limit adds the binary's
  # size. The malloc limit (any one allocation) stays 64 x max_len + 64 MiB.
  local rss=$limit
  [ -z "${SMOKE:-}" ] || rss=$(( limit + $(stat -c %s "$BIN_DIR/$t") / 1048576 ))
  mkdir -p "$corpus" "artifacts/$t"
  # glibc's allocator keeps freed memory per thread arena and raises its mmap threshold as
  # large blocks are freed, so the process's RSS creeps above what it holds; these keep the
  # RSS limit a measure of the input's memory.
  MALLOC_ARENA_MAX=1 MALLOC_MMAP_THRESHOLD_=131072 MALLOC_TRIM_THRESHOLD_=131072 \
  RUST_BACKTRACE=1 nice -n 19 "$BIN_DIR/$t" "$corpus" "seeds/$t" \
    -dict="dict/$dict" -max_len="$max" -rss_limit_mb="$rss" -malloc_limit_mb="$limit" \
    -timeout=10 -max_total_time="$secs" -print_final_stats=1 \
    -artifact_prefix="artifacts/$t/" \
    ${FUZZ_FORK:+-fork=1 -ignore_timeouts=1 -ignore_ooms=1 -ignore_crashes=0}
}

if [ "${1:-}" = "--smoke" ]; then
  SMOKE=1
  secs=${2:-30}
  start=$(date +%s)
  # cargo-fuzz has no --locked: check the committed Cargo.lock is current first.
  cargo +nightly metadata --locked --format-version 1 >/dev/null
  # The cold build is most of the smoke's time (CI starts from a fresh clone): by default only
  # the project's own crates get the coverage instrumentation, the dependencies are built
  # unoptimised, and their C and C++ (zstd, libFuzzer, FLIP, xatlas) at -O1 without debug
  # info (smoke-rustc.sh says why).
  if [ "${FUZZ_SMOKE_INSTRUMENT:-ours}" != all ] && [ -z "${RUSTC_WRAPPER:-}" ]; then
    export RUSTC_WRAPPER=$PWD/smoke-rustc.sh CFLAGS="${CFLAGS:-} -O1 -g0" \
      CXXFLAGS="${CXXFLAGS:-} -O1 -g0"
  fi
  cargo +nightly fuzz build "${BUILD_FLAGS[@]}"
  built=$(date +%s)
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  names=("${TARGETS[@]%% *}")
  failed=()
  # Two at a time by default (the CI machine has 2 cores).
  jobs=${FUZZ_JOBS:-2}
  for ((i = 0; i < ${#names[@]}; i += jobs)); do
    pids=()
    for t in "${names[@]:i:jobs}"; do
      run "$t" "$secs" "$tmp/$t" >"$tmp/$t.log" 2>&1 &
      pids+=("$!:$t")
    done
    for p in "${pids[@]}"; do
      if wait "${p%%:*}"; then
        echo "fuzz $(grep -h 'stat::number_of_executed_units' "$tmp/${p#*:}.log" | awk '{print $2}') runs: ${p#*:} ok"
      else
        failed+=("${p#*:}")
        echo "fuzz: ${p#*:} FAILED; its log:"
        tail -n 60 "$tmp/${p#*:}.log"
      fi
    done
  done
  echo "fuzz smoke: build $((built - start)) s, runs $(( $(date +%s) - built )) s"
  [ ${#failed[@]} -eq 0 ] || { echo "fuzz smoke: findings in ${failed[*]} (fuzz/artifacts/)"; exit 1; }
  exit 0
fi

[ $# -ge 2 ] || { sed -n '2,24p' "$0"; exit 2; }
t=$1 secs=$2 corpus=${3:-corpus/$1}
spec "$t" >/dev/null
run "$t" "$secs" "$corpus"
