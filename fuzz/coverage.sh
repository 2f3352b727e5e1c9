#!/usr/bin/env bash
# Line coverage of each target's reader and loader modules (fuzz/README.md, Results):
#   fuzz/coverage.sh TARGET...
# runs `cargo fuzz coverage` over fuzz/corpus/TARGET and fuzz/seeds/TARGET (a heavy build: every
# crate with -Cinstrument-coverage), then writes llvm-cov's report for the modules below to
# fuzz/coverage/TARGET/report.txt.
set -euo pipefail
cd "$(dirname "$0")"
LLVM=$(rustc +nightly --print sysroot)/lib/rustlib/x86_64-unknown-linux-gnu/bin
C=../crates
mods() {
  case $1 in
  ptx_read) echo $C/ptex/src/read.rs $C/ptex/src/format.rs $C/ptex/src/filter/*.rs ;;
  mesh_load) echo $C/mesh/src/obj.rs $C/mesh/src/gltf.rs $C/mesh/src/topology.rs $C/mesh/src/quads.rs $C/mesh/src/lib.rs ;;
  bake_model) echo $C/ptexpack/src/input/bake.rs $C/mesh/src/obj.rs $C/mesh/src/gltf.rs ;;
  faces_dir) echo $C/mesh/src/faces.rs $C/mesh/src/asset.rs $C/ptexpack/src/input/faces_export.rs ;;
  views_json) echo $C/reference/src/views.rs ;;
  verify_outdir) echo $C/verify/src/load.rs $C/format/src/manifest.rs ;;
  convert) echo $C/ptexpack/src/input/faceset.rs $C/mesh/src/asset.rs $C/reference/src/views.rs $C/ptexpack/src/convert/*.rs $C/ptexpack/src/settings.rs ;;
  *) echo "unknown target $1" >&2; exit 2 ;;
  esac
}
for t in "$@"; do
  m=$(mods "$t")
  nice -n 10 cargo +nightly fuzz coverage -O -s none --codegen-units 16 "$t" "corpus/$t" "seeds/$t"
  "$LLVM/llvm-cov" report "target/x86_64-unknown-linux-gnu/coverage/x86_64-unknown-linux-gnu/release/$t" \
    -instr-profile="coverage/$t/coverage.profdata" $m | tee "coverage/$t/report.txt"
done
