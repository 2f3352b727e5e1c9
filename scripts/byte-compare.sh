#!/usr/bin/env bash
# Byte identity of the converter between two builds: converts the same 27 cases (31 when binary
# A has the banded runtime) with binary A
# and binary B and compares every output file. Prints one line per case and the totals; exits 1
# when any file differs or is missing on one side. The cases cover every runtime, the memory
# budget's streamed path (--memory 16), sRGB, zstd, PNG debug output, f16/f32 and grey sources,
# subfaces, mixed resolutions and block compression (in memory, and over the budget from scratch
# files). Inputs are the project's own example and
# synthetic assets, plus ../shared/fixtures where it sits beside the checkout (those cases say
# "skipped" without it).
#
# Usage: scripts/byte-compare.sh OLD_PTEXPACK NEW_PTEXPACK [WORKDIR]
set -euo pipefail
cd "$(dirname "$0")/.."
a=$(realpath "$1")
b=$(realpath "$2")
work=${3:-$(mktemp -d)}
mkdir -p "$work"
shared=../shared/fixtures/ptex
ex=fixtures/example

# Synthetic inputs, made once with binary A (same generator either way: they are inputs).
"$a" bench make-input --faces 256 --res 32 "$work/grid256.ptx" >/dev/null
"$a" bench make-input --strips 6 "$work/strips.ptx" >/dev/null
# Its arrays (22 MB) take more than half of --memory 16: compressed from scratch files.
"$a" bench make-input --faces 1024 --res 64 "$work/grid1024.ptx" >/dev/null

cases=()
add() { cases+=("$*"); }
add "example-discard-traverse|$ex/cube.obj --ptex $ex/cube.ptx --runtime discard,traverse"
add "example-every|$ex/cube.obj --ptex $ex/cube.ptx --runtime discard,discard-plain,traverse,traverse-corners,bordered,naive,atlas"
add "example-memory16|$ex/cube.obj --ptex $ex/cube.ptx --runtime discard,discard-plain,traverse,bordered,naive --memory 16"
add "example-srgb|$ex/cube.obj --ptex $ex/cube.ptx --color-space srgb --runtime discard,traverse,bordered"
add "example-zstd|$ex/cube.obj --ptex $ex/cube.ptx --zstd 3 --runtime discard,traverse"
add "example-png|$ex/cube.obj --ptex $ex/cube.ptx --format png --runtime discard,traverse,bordered,naive"
add "example-maxres|$ex/cube.obj --ptex $ex/cube.ptx --max-res 8 --mip-levels 2 --runtime discard,traverse"
add "example-bc7|$ex/cube.obj --ptex $ex/cube.ptx --compress bc7 --bc-quality very-fast --runtime discard,traverse"
add "example-bc-auto|$ex/cube.obj --ptex $ex/cube.ptx --compress auto --runtime discard,traverse,bordered"
add "grid256-discard-traverse|--ptex $work/grid256.ptx --runtime discard,traverse"
add "grid256-memory16|--ptex $work/grid256.ptx --memory 16 --runtime discard,traverse,naive"
add "grid256-bc1|--ptex $work/grid256.ptx --compress bc1 --runtime discard,traverse"
add "grid1024-bc1-memory16|--ptex $work/grid1024.ptx --compress bc1 --memory 16 --runtime discard,traverse"
add "example-atlas-bc7|$ex/cube.obj --ptex $ex/cube.ptx --compress bc7 --bc-quality very-fast --runtime atlas,discard"
add "strips-every|--ptex $work/strips.ptx --runtime discard,discard-plain,traverse,traverse-corners,bordered,naive"
add "cube-rgb8|$shared/generated/cube.obj --ptex $shared/generated/cube_rgb8.ptx --runtime discard,discard-plain,traverse,traverse-corners,bordered,naive"
add "cube-nomip|$shared/generated/cube.obj --ptex $shared/generated/cube_rgb8_nomip.ptx --runtime discard,traverse"
add "cube-f16|$shared/generated/cube.obj --ptex $shared/generated/cube_rgba_f16.ptx --runtime discard,traverse,bordered"
add "cube-f32|$shared/generated/cube.obj --ptex $shared/generated/cube_rgba_f32.ptx --float f32 --runtime discard,traverse,bordered"
add "cube-tanvec|$shared/generated/cube.obj --ptex $shared/generated/cube_tanvec_f32.ptx --runtime discard,traverse"
add "house-subfaces|$shared/generated/house.obj --ptex $shared/generated/house_subfaces_rgb8.ptx --runtime discard,traverse,traverse-corners,bordered,naive"
add "grid5-tiled|$shared/generated/grid5.obj --ptex $shared/generated/grid5_const_tiled_rgb8.ptx --max-res 64 --runtime discard,traverse"
add "pyramid-subfaces|$shared/generated/pyramid.obj --ptex $shared/generated/pyramid_subfaces_rgb8.ptx --runtime discard,traverse,bordered,naive"
add "teapot-discard-traverse|$shared/disney/teapot/teapot.obj --ptex $shared/disney/teapot/teapot.ptx --runtime discard,traverse"
add "teapot-bc-auto|$shared/disney/teapot/teapot.obj --ptex $shared/disney/teapot/teapot.ptx --compress auto --runtime discard,traverse"
add "teapot-memory16|$shared/disney/teapot/teapot.obj --ptex $shared/disney/teapot/teapot.ptx --memory 16 --runtime discard,traverse,bordered"
add "holeycube|$shared/disney/holeycube/holeycube.obj --ptex $shared/disney/holeycube/holeycube.ptx --runtime discard,traverse,naive"

# The banded runtime (when binary A has it): the default since it landed.
if "$a" convert --help 2>/dev/null | grep -q banded; then
    add "example-banded|$ex/cube.obj --ptex $ex/cube.ptx --runtime banded"
    add "grid256-banded-memory16|--ptex $work/grid256.ptx --runtime banded,discard --memory 16"
    add "teapot-banded|$shared/disney/teapot/teapot.obj --ptex $shared/disney/teapot/teapot.ptx --runtime banded --compress auto"
    add "house-banded|$shared/generated/house.obj --ptex $shared/generated/house_subfaces_rgb8.ptx --runtime banded --max-res 8"
fi

differ=0 files=0 skipped=0
for c in "${cases[@]}"; do
    name=${c%%|*}
    args=${c#*|}
    if [[ $args == *"$shared"* ]] && ! [ -d "$shared" ]; then
        echo "$name: skipped (no ../shared/fixtures)"
        skipped=$((skipped + 1))
        continue
    fi
    rm -rf "$work/a-$name" "$work/b-$name"
    # shellcheck disable=SC2086
    "$a" convert $args -o "$work/a-$name" -q >/dev/null 2>"$work/a-$name.err" || { echo "$name: A failed: $(head -1 "$work/a-$name.err")"; differ=1; continue; }
    # shellcheck disable=SC2086
    "$b" convert $args -o "$work/b-$name" -q >/dev/null 2>"$work/b-$name.err" || { echo "$name: B failed: $(head -1 "$work/b-$name.err")"; differ=1; continue; }
    n=$(find "$work/a-$name" -type f | wc -l)
    files=$((files + n))
    if diff -rq "$work/a-$name" "$work/b-$name" >"$work/$name.diff"; then
        echo "$name: $n files identical"
    else
        echo "$name: DIFFERS"; sed 's/^/    /' "$work/$name.diff" | head -5
        differ=1
    fi
done
echo "${#cases[@]} cases ($skipped skipped), $files files compared: $([ $differ = 0 ] && echo all identical || echo DIFFERENCES)"
exit $differ
