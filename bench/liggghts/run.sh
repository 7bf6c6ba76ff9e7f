#!/usr/bin/env bash
# The sheared-box benchmark (docs/BENCH_CASE.md) in LIGGGHTS 3.8, to time beside
# `studies bench --case sheared-box` in the same sitting.
#
# usage: bench/liggghts/run.sh [VARIANT=a|b|c] [NP=1|2|...] [NSTEPS=3000]
#
# Needs:
#   LIGGGHTS      the LIGGGHTS 3.8 binary (a path, or a name on PATH; default: liggghts,
#                 as Debian's `apt-get install liggghts` installs it)
#   mpirun        on PATH when NP > 1 (Debian: openmpi-bin)
#   python3       to write the initial lattice (bench/gen_lattice.py)
# Optional:
#   BENCH_WORK    work folder (default: a new temporary one); the settled bed is kept there, so
#                 a second run with the same BENCH_WORK only times
#   NSETTLE       settling steps (default 20000)
#
# The last line is particle_steps_per_s=<N * steps / loop time of the timed phase>.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
VARIANT=${1:-a}
NP=${2:-1}
NSTEPS=${3:-3000}
NSETTLE=${NSETTLE:-20000}
LIGGGHTS=${LIGGGHTS:-liggghts}

case "$VARIANT" in a | b | c) ;; *)
  echo "run.sh: VARIANT must be a, b or c (got $VARIANT)" >&2
  exit 2
  ;;
esac
need() {
  command -v "$1" >/dev/null 2>&1 || {
    echo "run.sh: $1 not found; $2" >&2
    exit 2
  }
}
need "$LIGGGHTS" "set LIGGGHTS to the path of a LIGGGHTS 3.8 binary"
need python3 "it writes the initial lattice"
if [ "$NP" -gt 1 ]; then need mpirun "NP > 1 runs LIGGGHTS under MPI (Debian: openmpi-bin)"; fi

work=${BENCH_WORK:-$(mktemp -d)}
mkdir -p "$work"
cp "$here"/in.* "$here"/model_*.in "$work"/
cd "$work"
export OMP_NUM_THREADS=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
launch() {
  local np=$1
  shift
  if [ "$np" -eq 1 ]; then "$@"; else mpirun --allow-run-as-root --oversubscribe -np "$np" "$@"; fi
}
[ -f init.data ] || python3 "$here/../gen_lattice.py" init.data
[ -f settled.data ] || launch 1 "$LIGGGHTS" -in in.settle -var datafile init.data -var variant a \
  -var nsettle "$NSETTLE" -var outfile settled.data -log log.settle -echo none -screen none
launch "$NP" "$LIGGGHTS" -in in.timed -var datafile settled.data -var variant "$VARIANT" \
  -var nsteps "$NSTEPS" -log log.timed -echo none -screen none
echo "work folder: $work" >&2
line=$(grep '^Loop time of' log.timed | tail -n 1)
echo "$line"
echo "$line" | awk '{for(i=1;i<=NF;i++){if($i=="of"&&!t)t=$(i+1); if($i=="for")s=$(i+1); if($i=="with")n=$(i+1)}} END{printf "particle_steps_per_s=%.0f\n", n*s/t}'
