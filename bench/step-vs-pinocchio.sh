#!/usr/bin/env bash
# One controller step (criterion, `cargo bench -p strata-control --bench step`) as a ratio
# to Pinocchio's dynamics bundle {FK, J, J̇, M, C, g} (bench/pinocchio-cpp) on the same
# robot, timed just before and just after in the same minute. A machine's speed can
# change from minute to minute; the ratio measured in the same minute is what carries over.
#
#   bench/step-vs-pinocchio.sh [ROUNDS]     (default 3)
#
# Per round and step it prints the criterion median (µs), the bundle before/after (µs) and
# the ratio; then the median ratio over the rounds per step. The first call builds the
# Pinocchio harness (a venv with the `pin` wheel, a few minutes).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
ROUNDS="${1:-3}"
cd "$ROOT"
BENCH="$(cargo bench -p strata-control --bench step --no-run --message-format=json 2>/dev/null |
  python3 -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "step" and m.get("executable"):
        print(m["executable"])' | tail -n 1)"
[ -x "$BENCH" ] || { echo "could not build the step benchmark" >&2; exit 1; }
bundles() {
  bash "$HERE/pinocchio-cpp/run.sh" --robots planar6,icub17 --items bundle 2>/dev/null |
    awk '$3 == "bundle" { printf "%s %s ", $1, $4 }'
}
OUT="$(mktemp)"
trap 'rm -f "$OUT"' EXIT
for r in $(seq 1 "$ROUNDS"); do
  pre="$(bundles)"
  steps="$("$BENCH" --bench 2>&1 | awk '/^controller_step\// { name = $1 } /time:/ && name { print name, $4, $5; name = "" }')"
  post="$(bundles)"
  [ -n "$steps" ] || { echo "no criterion estimates from $BENCH" >&2; exit 1; }
  [ -n "$pre" ] && [ -n "$post" ] || { echo "the Pinocchio bundle timing failed (bench/pinocchio-cpp/run.sh)" >&2; exit 1; }
  printf '%s\n' "round $r" "pre $pre" "post $post" "$steps" >> "$OUT"
done
python3 - "$OUT" <<'EOF'
import statistics, sys
unit = {"ns": 1e-3, "µs": 1.0, "ms": 1e3}
ratios = {}
rows = [l.split() for l in open(sys.argv[1])]
bundle = {}
round_no = 0
print(f"{'round':<6} {'step':<40} {'step µs':>9} {'bundle µs pre/post':>20} {'ratio':>7}")
for w in rows:
    if w[0] == "round":
        round_no = int(w[1]); bundle = {}
    elif w[0] in ("pre", "post"):
        for k in range(1, len(w) - 1, 2):
            bundle.setdefault(w[k], []).append(float(w[k + 1]) / 1000)
    else:
        name, t, u = w[0], float(w[1]), w[2]
        t *= unit[u]
        robot = "planar6" if "planar6" in name else "icub17"
        b = bundle.get(robot, [])
        if len(b) < 2:
            continue
        ratio = t / (0.5 * (b[0] + b[1]))
        ratios.setdefault(name, []).append(ratio)
        print(f"{round_no:<6} {name:<40} {t:9.2f} {b[0]:9.2f} / {b[1]:<8.2f} {ratio:7.2f}")
print()
for name, v in ratios.items():
    print(f"median ratio {name:<40} {statistics.median(v):.2f}  (range {min(v):.2f}-{max(v):.2f}, {len(v)} rounds)")
EOF
