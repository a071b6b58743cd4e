#!/usr/bin/env bash
# One short command that measures a real GPU: builds gnomon, runs `gnomon bench --json` (CPU
# and GPU rows, dense and summary, end to end and kernel-only) on the adapter wgpu ranks first
# (hardware before software), prints the rows, and exits non-zero when that adapter is a
# software rasterizer (lavapipe, llvmpipe, WARP, SwiftShader) or there is none, so a figure
# from a software adapter is never taken for a GPU's.
#
#   bash scripts/gpu.sh [--sets 1000,100000] [--samples 1000]   (extra flags go to gnomon bench)
#   GNOMON_BIN=path/to/gnomon bash scripts/gpu.sh ...            (a binary built elsewhere)
#
# GPU machines often have no Rust toolchain and no network: build on another x86-64 machine
# (`cargo build --release --bin gnomon`; the build targets x86-64-v3, see .cargo/config.toml),
# copy target/release/gnomon over with this checkout, and name it in GNOMON_BIN. The binary
# needs the Vulkan loader (libvulkan.so.1) and the device's driver there; wgpu finds the
# driver through the loader's usual search (VK_DRIVER_FILES names an ICD file outside it).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ -n "${GNOMON_BIN:-}" ]]; then
    bin="$GNOMON_BIN"
    [[ -x "$bin" ]] || { echo "scripts/gpu.sh: GNOMON_BIN=$bin is not an executable" >&2; exit 2; }
else
    cargo build --release --locked --bin gnomon >&2
    bin=./target/release/gnomon
fi
"$bin" --version >&2
out="$("$bin" bench --json --no-single-thread "$@")"
printf '%s\n' "$out"
printf '%s' "$out" | python3 -c '
import json, sys
rows = [r for r in json.load(sys.stdin) if r["backend"] == "gpu"]
if not rows:
    sys.exit("scripts/gpu.sh: no GPU rows: no adapter")
soft = [r["adapter"] for r in rows if r["software"]]
if soft:
    sys.exit(f"scripts/gpu.sh: the adapter is a software one ({soft[0]}): not a GPU measurement")
r = rows[0]
print("scripts/gpu.sh: measured on %s (%s, %s)" % (r["adapter"], r["adapter_backend"], r["driver"]), file=sys.stderr)
'
