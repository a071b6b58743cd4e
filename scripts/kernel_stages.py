"""The CPU summary kernel's cost a sample, stage by stage (item 1 of the performance work:
"profile first and write down the cost per sample by stage").

    python scripts/kernel_stages.py [--sets 30000] [--target-dir /tmp/gnomon-lines]

It builds gnomon in release with line tables only (`CARGO_PROFILE_RELEASE_DEBUG=line-tables-only`,
into its own target directory, so the project's build is left as it is; the code is the same,
only the debug sections differ), runs `gnomon bench --cpu-only --no-single-thread` on one thread
(`RAYON_NUM_THREADS=1`) under `perf record -e cpu-clock`, takes the samples that land in
`gnomon::eval::uniform::summary` (the whole constant-rate summary kernel is inlined into it),
and gives each to a stage by its inline chain (`llvm-symbolizer -i`): the innermost frame that
is one of the kernel's functions, and inside `turning` the part of the function its line is in
(found by the comments that open each part, not by fixed line numbers). Samples whose
instruction LLVM merged from several inlined sites keep no stage in their location; they are
printed as such. The cost a sample is the share times the kernel's one-thread time a sample
from the same run's `cpu summary` row.

Needs perf (software events are enough) and llvm-symbolizer (Debian: llvm).
"""

import argparse
import collections
import os
import re
import subprocess
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KERNEL = "gnomon::eval::uniform::summary"

# The parts of `turning` (src/eval/uniform.rs), each opened by a line that contains the text.
TURNING_PARTS = [
    ("let u = (offset", "polar cubic x(u)"),
    ("let (dphi, cp) = atan2_and_reciprocal", "atan2 of phi - phi_i, cos(phi)"),
    ("let sp = x * cp", "phi's derivatives"),
    ("// §4 radial interpolant", "radial cubic l and its chain rule"),
    ("// §6 the tip", "tip derivatives (l e^{i phi}, turning frame)"),
]

# Kernel functions that are a stage whole, innermost first wins. Closures are not stages: a
# sample in one goes to the function it is in (the summary's per-four-samples closure is called
# from `for_each_quad`, the loop).
STAGES = {
    "atan2_and_reciprocal": "atan2 of phi - phi_i, cos(phi)",
    "sign_mask": "atan2 of phi - phi_i, cos(phi)",
    "compose": "radial cubic l and its chain rule",
    "forces": "forces (Lagrange, steady rate)",
    "joints": "forces (Lagrange, steady rate)",
    "figures": "squared magnitudes of v, a, jerk",
    "push_lanes": "summary slots (sums and peaks)",
    "of": "loop: segment constants, sample times, weights",
    "blend": "loop: segment constants, sample times, weights",
    "for_each_quad": "loop: segment constants, sample times, weights",
}
MERGED = "no stage in the location (instructions merged from several inlined sites)"


def turning_starts():
    """Line numbers where each part of `turning` starts, in order."""
    lines = open(os.path.join(ROOT, "src", "eval", "uniform.rs")).read().split("\n")
    start = next(i for i, l in enumerate(lines) if l.startswith("fn turning("))
    out = []
    for marker, name in TURNING_PARTS:
        at = next(i for i in range(start, len(lines)) if marker in lines[i])
        out.append((at + 1, name))
    return out


def stage_of(chain, parts):
    """The stage of one sample from its inline chain [(function, file, line)], innermost first."""
    for i, (func, path, line) in enumerate(chain):
        if not path.endswith("eval/uniform.rs") and not path.endswith("eval/summary.rs"):
            continue
        if func == "cubic":
            # Its caller's line says which cubic.
            caller = chain[i + 1][2] if i + 1 < len(chain) else 0
            return parts[3][1] if caller >= parts[3][0] else parts[0][1]
        if func == "turning":
            name = parts[0][1]
            for first, part in parts:
                if line >= first:
                    name = part
            return name
        if func in STAGES:
            return STAGES[func]
    return MERGED


def symbolize(binary, addrs):
    """Inline chains of `addrs`, one list of (function, file, line) each."""
    out = subprocess.run(["llvm-symbolizer", f"--obj={binary}", "-i", "-C", "-f"],
                         input="\n".join(hex(a) for a in addrs), capture_output=True, text=True,
                         check=True).stdout
    chains = []
    for block in out.strip().split("\n\n"):
        rows = block.split("\n")
        chain = []
        for func, loc in zip(rows[0::2], rows[1::2]):
            m = re.match(r"(.*):(\d+):\d+$", loc)
            name = re.sub(r"<.*>$", "", func)
            chain.append((name, m.group(1) if m else loc, int(m.group(2)) if m else 0))
        chains.append(chain)
    return chains


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sets", type=int, default=30000)
    ap.add_argument("--target-dir", default=os.path.join(tempfile.gettempdir(), "gnomon-lines"))
    a = ap.parse_args()
    env = dict(os.environ, CARGO_PROFILE_RELEASE_DEBUG="line-tables-only")
    subprocess.run(["cargo", "build", "--release", "--bin", "gnomon", "--target-dir", a.target_dir],
                   cwd=ROOT, env=env, check=True)
    binary = os.path.join(a.target_dir, "release", "gnomon")
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        run = subprocess.run(["perf", "record", "-q", "-e", "cpu-clock", "-F", "4000", "-o", data,
                              binary, "bench", "--cpu-only", "--no-single-thread", "--sets", str(a.sets)],
                             env=dict(os.environ, RAYON_NUM_THREADS="1"), capture_output=True, text=True,
                             check=True)
        row = next(l for l in run.stdout.split("\n") if "cpu summary" in l)
        rate = float(re.search(r"([\d.]+) M/s", row).group(1)) * 1e6
        script = subprocess.run(["perf", "script", "-i", data, "-F", "ip,sym,symoff"],
                                capture_output=True, text=True, check=True).stdout
    offsets = collections.Counter(int(m.group(1), 16)
                                  for m in re.finditer(re.escape(KERNEL) + r"\+0x([0-9a-f]+)", script))
    nm = subprocess.run(["nm", "-C", binary], capture_output=True, text=True, check=True).stdout
    base = next(int(l.split()[0], 16) for l in nm.split("\n") if l.endswith(" " + KERNEL))
    addrs = sorted(offsets)
    parts = turning_starts()
    stages = collections.Counter()
    for off, chain in zip(addrs, symbolize(binary, [base + o for o in addrs])):
        stages[stage_of(chain, parts)] += offsets[off]
    total = sum(stages.values())
    ns = 1e9 / rate
    print(f"one thread, {a.sets} sets x 1,000 samples: {rate / 1e6:.2f} M samples/s, {ns:.1f} ns a sample;"
          f" {total} perf samples in the kernel")
    for name, n in stages.most_common():
        print(f"  {100 * n / total:5.1f}%  {ns * n / total:5.1f} ns  {name}")


if __name__ == "__main__":
    main()
