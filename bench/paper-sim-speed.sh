#!/usr/bin/env bash
# Speed of one 10 s paper-sim run at 1 kHz (criterion) against a yardstick timed
# beside it on the same machine: Pinocchio's planar-6 bundle {FK, J, J̇, M, C, g}
# (bench/pinocchio-cpp). A machine's speed can change from minute to minute (frequency
# scaling, other load); the run's ratio to the yardstick measured in the same minute is
# what carries over between machines.
#
#   bench/paper-sim-speed.sh [ROUNDS] [CONTROLLER] [MODE]
#     ROUNDS      criterion runs, each between two bundle timings (default 5)
#     CONTROLLER  classical | local | global (default classical)
#     MODE        continuous | sampled (default continuous)
#
# Per round it prints the criterion estimate (ms), the bundle before/after (µs) and the run
# in bundles.
# The first call builds the Pinocchio harness (a venv with the `pin` wheel from PyPI, a few
# minutes); see bench/pinocchio-cpp/README.md.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
ROUNDS="${1:-5}"
CTRL="${2:-classical}"
MODE="${3:-continuous}"
NAME="paper-sim-10s/$CTRL-$MODE"
cd "$ROOT"
BENCH="$(cargo bench -p strata-sim --bench sim --no-run --message-format=json 2>/dev/null |
  python3 -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "sim" and m.get("executable"):
        print(m["executable"])' | tail -n 1)"
[ -x "$BENCH" ] || { echo "could not build the sim benchmark" >&2; exit 1; }
bundle() {
  bash "$HERE/pinocchio-cpp/run.sh" --robots planar6 --items bundle 2>/dev/null |
    awk '$1 == "planar6" && $3 == "bundle" { print $4 }'
}
printf "%-8s %10s %18s %10s\n" round "run ms" "bundle µs (pre/post)" bundles
for r in $(seq 1 "$ROUNDS"); do
  pre="$(bundle)"
  est="$("$BENCH" --bench "$NAME" 2>&1 | awk '/time:/ { gsub(/\[/, ""); print $4 " " $5 }')"
  post="$(bundle)"
  [ -n "$est" ] || { echo "no criterion estimate for $NAME" >&2; exit 1; }
  [ -n "$pre" ] && [ -n "$post" ] || { echo "the Pinocchio bundle timing failed (bench/pinocchio-cpp/run.sh)" >&2; exit 1; }
  python3 - "$r" $est "$pre" "$post" <<'EOF'
import sys
r, est, unit, pre, post = sys.argv[1], float(sys.argv[2]), sys.argv[3], float(sys.argv[4]), float(sys.argv[5])
est *= {"s": 1000.0, "ms": 1.0, "µs": 1e-3}[unit]
b = 0.5 * (pre + post) / 1000.0  # µs
n = est * 1000.0 / b             # the run in bundles
print(f"{r:<8} {est:10.1f} {pre/1000:8.2f} / {post/1000:<8.2f} {n:10.0f}")
EOF
done
