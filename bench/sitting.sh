#!/usr/bin/env bash
# One benchmark sitting: the sheared box (variants a, b, c) alternating with LIGGGHTS 3.8
# (bench/liggghts/run.sh), then the feeder case, on 1 and 2 threads, ROUNDS times. Run it on
# an otherwise idle machine; the lines it prints are what the README's benchmark table gives.
#
# usage: bench/sitting.sh [ROUNDS=2] [STEPS=3000]
#
# Needs the release binary (`cargo build --release`; STUDIES overrides its path) and what
# bench/liggghts/run.sh needs (LIGGGHTS, mpirun). BENCH_WORK keeps LIGGGHTS's settled bed
# between sittings (default: $HOME/.cache/feedtwin-liggghts).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
ROUNDS=${1:-2}
STEPS=${2:-3000}
STUDIES=${STUDIES:-$here/../target/release/studies}
export BENCH_WORK=${BENCH_WORK:-$HOME/.cache/feedtwin-liggghts}
[ -x "$STUDIES" ] || {
  echo "sitting.sh: $STUDIES not found; run cargo build --release first" >&2
  exit 2
}
ours() {
  "$STUDIES" bench "$@" --steps "$STEPS" 2>/dev/null |
    grep -E '^(particle_steps_per_s|peak_rss_mb|rebuilds)=' | tr '\n' ' '
}
for round in $(seq 1 "$ROUNDS"); do
  for t in 1 2; do
    for v in a b c; do
      echo "round=$round feedtwin sheared-box v=$v threads=$t $(ours --case sheared-box --variant "$v" --threads "$t")"
      echo "round=$round liggghts sheared-box v=$v np=$t $(bash "$here/liggghts/run.sh" "$v" "$t" "$STEPS" 2>/dev/null | tail -n 1)"
    done
    echo "round=$round feedtwin feeder threads=$t $(ours --case feeder --threads "$t")"
  done
done
