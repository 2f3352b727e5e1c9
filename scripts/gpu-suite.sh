#!/usr/bin/env bash
# The verifier's full suite on whatever adapter this machine has (a real GPU where there is
# one): every preset at full size with the default reference sampling, every runtime at MSAA
# 1/2/4/8, timed at 1024x1024, and the budget sweep over --max-res 4..128 (the presets' largest
# faces are 128). Writes REPORTDIR (default gpu-report/) with report.json, the images, the charts
# and index.html, and prints the table. Usage: scripts/gpu-suite.sh [REPORTDIR] [extra verify
# flags...]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-gpu-report}
shift || true
cargo build --release --locked -p ptexpack-cli
# Where Cargo put the binary: CARGO_TARGET_DIR when set (relative to here, as Cargo reads it).
bin=${CARGO_TARGET_DIR:-target}/release/ptexpack
exec "$bin" verify --msaa 1,2,4,8 --frames 20 --time-size 1024x1024 \
    --sweep-max-res 4,8,16,32,64,128 -o "$out" "$@"
