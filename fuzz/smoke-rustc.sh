#!/bin/sh
# RUSTC_WRAPPER of the CI smoke (run.sh --smoke), which must build from a fresh clone and run
# every target in under 5 minutes on 2 cores. Everything is built unoptimised (-Copt-level=0):
# the project's crates (path dependencies under this repository) with cargo-fuzz's coverage
# instrumentation and line tables, crates from outside (the registry's: wgpu, naga, image,
# gltf, ...) without the instrumentation and without debug info. Optimising and instrumenting
# the dependencies was three quarters of a cold build's CPU time (fuzz/README.md), and a 30 s
# smoke on the seeds needs neither the speed nor guidance inside them; the campaign's builds
# (`cargo fuzz build`, README.md) optimise and instrument everything. `--cfg fuzzing` stays on
# for every crate. Later -C options override earlier ones, so the overrides are appended.
rustc=$1
shift
# The repository, as a logical and as a physical path (cargo may give either).
root=$(cd "$(dirname "$0")/.." && pwd)
real=$(cd "$root" && pwd -P)
case "${CARGO_MANIFEST_DIR:-}" in
"$root" | "$root"/* | "$real" | "$real"/*) exec "$rustc" "$@" -Copt-level=0 ;;
esac
for a in "$@"; do
  shift
  case "$a" in
  -Cpasses=sancov-module | -Cllvm-args=-sanitizer-coverage-* | -Cllvm-args=-simplifycfg-branch-fold-threshold=0) ;;
  *) set -- "$@" "$a" ;;
  esac
done
exec "$rustc" "$@" -Copt-level=0 -Cdebuginfo=0
