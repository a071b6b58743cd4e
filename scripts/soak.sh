#!/usr/bin/env bash
# Soak run (not in CI): 10^6 generated sets of 200 samples with mixed rules, radial laws, time
# laws, open and closed sets, through the CPU and the GPU summary paths; prints NaN and panic
# counts, invalid rows by class and the worst CPU/GPU disagreement per field.
#   bash scripts/soak.sh [SETS]
set -euo pipefail
cd "$(dirname "$0")/.."
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
cargo run --release --locked --example soak -- "${1:-1000000}"
