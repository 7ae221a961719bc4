#!/bin/bash
# Run a shallowbox sweep as a SLURM job array, one shard per array task, then merge.
#
#   sbatch --array=0-15 scripts/slurm_sweep.sh maps/sweep_fig6.toml --full
#
# Each task runs `shallowbox sweep SPEC --shard K/N` on all cores of its node (points in
# parallel, one core per point) and writes PREFIX.shard-K-of-N.csv (+ .timing.csv); a killed or
# preempted task resumes where it stopped when requeued (the .partial file keeps every finished
# point). The last task to finish merges the shards into PREFIX.csv (byte for byte the CSV of an
# unsharded run) and draws the spec's figures; `merge` refuses to run while a shard is missing,
# so running it again by hand after a failed task is safe:
#
#   shallowbox merge results/sweeps/fig6_full.shard-*-of-16.csv \
#       --out results/sweeps/fig6_full.csv --spec maps/sweep_fig6.toml --full
#
#SBATCH --job-name=shallowbox-sweep
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=32
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail

SPEC=${1:?usage: sbatch --array=0-(N-1) scripts/slurm_sweep.sh SPEC.toml [--full]}
shift
EXTRA=("$@")                                   # e.g. --full
BIN=${SHALLOWBOX:-./target/release/shallowbox}
K=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-N)}
N=${SLURM_ARRAY_TASK_COUNT:?run as a job array}
THREADS=${SLURM_CPUS_PER_TASK:-$(nproc)}

# shard K of N: the points with index % N == K
"$BIN" sweep "$SPEC" "${EXTRA[@]}" --shard "$K/$N" --threads "$THREADS" --quiet

# the output prefix: the spec's `out` (with _full for --full), as `sweep` names the shards
PREFIX=$(sed -n 's/^out *= *"\(.*\)"/\1/p' "$SPEC" | head -1)
for a in "${EXTRA[@]}"; do [ "$a" = "--full" ] && PREFIX="${PREFIX}_full"; done

# the last shard to finish merges (a lock makes "last" unambiguous on a shared file system)
DONE="$PREFIX.shards-done"
(
  flock 9
  echo "$K" >> "$DONE"
  if [ "$(sort -u "$DONE" | wc -l)" -eq "$N" ]; then
    "$BIN" merge "$PREFIX".shard-*-of-"$N".csv --out "$PREFIX.csv" --spec "$SPEC" "${EXTRA[@]}"
    rm -f "$DONE"
  fi
) 9> "$PREFIX.lock"
