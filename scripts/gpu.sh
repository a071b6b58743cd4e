#!/usr/bin/env bash
# One short command that measures a real GPU: builds gnomon, runs `gnomon bench --json` (CPU
# and GPU rows, dense and summary, end to end and kernel-only, the f32 kernels and, where the
# adapter has f64 shaders, the f64 ones: `gpu64`) on the adapter wgpu ranks first (hardware
# before software), prints the rows and the f64/f32 throughput ratios, then runs a GPU sweep
# with `--top` (its best rows rechecked in f64) and prints what the recheck moved and the
# f32 rows' error bounds. It exits non-zero when that adapter is a software rasterizer
# (lavapipe, llvmpipe, WARP, SwiftShader) or there is none, so a figure from a software
# adapter is never taken for a GPU's (GNOMON_ALLOW_SOFTWARE=1 runs it there anyway, to try
# the script).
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
import os
every = json.load(sys.stdin)
rows = [r for r in every if r["backend"] == "gpu"]
if not rows:
    sys.exit("scripts/gpu.sh: no GPU rows: no adapter")
soft = [r["adapter"] for r in rows if r["software"]]
if soft and not os.environ.get("GNOMON_ALLOW_SOFTWARE"):
    sys.exit(f"scripts/gpu.sh: the adapter is a software one ({soft[0]}): not a GPU measurement")
r = rows[0]
print("scripts/gpu.sh: measured on %s (%s, %s)" % (r["adapter"], r["adapter_backend"], r["driver"]), file=sys.stderr)
by = {(r["sets"], r["path"]): r for r in every}
for (sets, path), r in sorted(by.items()):
    if path.startswith("gpu64"):
        f32 = by.get((sets, path.replace("gpu64", "gpu", 1)))
        if f32:
            kernel = ""
            if r["kernel_samples_per_s"] and f32["kernel_samples_per_s"]:
                kernel = ", kernel-only %.3f" % (r["kernel_samples_per_s"] / f32["kernel_samples_per_s"])
            print("scripts/gpu.sh: f64/f32 %s, %d sets: end to end %.3f%s"
                  % (path[6:], sets, r["samples_per_s"] / f32["samples_per_s"], kernel), file=sys.stderr)
if not any(r["backend"] == "gpu64" for r in every):
    print("scripts/gpu.sh: no f64 rows: the adapter has no f64 shaders", file=sys.stderr)
'

# A GPU sweep whose best rows are rechecked in f64 (what --top does on the f32 path), and the
# error bounds its f32 rows carry.
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin" sweep --sets 200000 --seed 24 --backend gpu --top 20 --out "$tmp/sweep.csv" 2>"$tmp/sweep.log" >/dev/null
grep -i "recheck\|reference (f64)\|top" "$tmp/sweep.log" >&2 || true
python3 - "$tmp/sweep.csv" <<'PY' >&2
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
bounds = sorted(float(r["error_bound"]) for r in rows if r["error_bound"])
if bounds:
    q = lambda f: bounds[min(len(bounds) - 1, int(f * len(bounds)))]
    print("scripts/gpu.sh: error_bound of %d f32 rows: min %.2e, median %.2e, 99%% %.2e, max %.2e"
          % (len(bounds), bounds[0], statistics.median(bounds), q(0.99), bounds[-1]))
print("scripts/gpu.sh: %d rows without a bound (rechecked in f64, or invalid)"
      % sum(1 for r in rows if not r["error_bound"]))
PY
