#!/bin/bash
# Run a shallowbox sweep as a SLURM job array: one shard per array task, merged by the last task.
#
# Submit (from the directory the spec's paths are relative to, usually the repository root):
#
#   scripts/slurm_sweep.sh --shards 16 maps/sweep_fig6.toml --full
#
#   --shards N     the sweep is cut into N shards, shard K = the points with index % N == K (required)
#   --tasks LIST   the array tasks to submit (default 0-(N-1)); `--tasks 3` resubmits shard 3 of N
#   --cpus C       CPUs per task, one point per CPU (default $SHALLOWBOX_CPUS, else the CPU count
#                  of the smallest node of the partition, from sinfo)
#   --time T       time limit per task (default 04:00:00)
#   --full         the spec's [full] variant (its own outputs, `out`_full by default)
#
# Submitting first runs `shallowbox sweep SPEC --check` (a bad spec is refused here, with the
# usual one-line error, and nothing is submitted), then sbatch with the shard count N exported
# (SHALLOWBOX_SHARDS), the spec and the binary as absolute paths and the submit directory as the
# tasks' working directory, so the spec's relative paths (out, scene_file, figure files) mean
# what they mean here. sbatch's own variables (SBATCH_PARTITION, SBATCH_ACCOUNT, ...) apply.
# Prints the job id on stdout.
#
# Each task runs `shallowbox sweep SPEC --shard K/N` on its CPUs and writes
# PREFIX.shard-K-of-N.csv (+ .timing.csv, + .csv.spec: what it was run with); a killed,
# cancelled or preempted task resumes where it stopped when requeued or resubmitted (the
# .partial file keeps every finished point). The task that finds all N shards finished (under a
# flock) merges them into PREFIX.csv (byte for byte the CSV of an unsharded run) and draws the
# spec's figures. `merge --spec` refuses a missing shard and shards run with another spec, so the
# merge can be run again by hand at any time (`--print-out` gives PREFIX.csv):
#
#   shallowbox merge results/sweeps/fig6_full.shard-*-of-16.csv \
#       --out results/sweeps/fig6_full.csv --spec maps/sweep_fig6.toml --full
#
# `sbatch --array=... scripts/slurm_sweep.sh SPEC` directly also works when
# SHALLOWBOX_SHARDS=N is exported (sbatch --export=ALL,SHALLOWBOX_SHARDS=N); N is never taken
# from the array's size, so any array (e.g. --array=3) runs the shards it names.
#
#SBATCH --job-name=shallowbox-sweep
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --time=04:00:00
#SBATCH --requeue
set -euo pipefail

die() { echo "slurm_sweep.sh: $*" >&2; exit 2; }
is_count() { [[ "$1" =~ ^[0-9]+$ ]] && [ "$1" -gt 0 ]; }

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    # ---- submit ----
    N=${SHALLOWBOX_SHARDS:-}
    CPUS=${SHALLOWBOX_CPUS:-}
    TASKS=""
    TIME=04:00:00
    SPEC=""
    EXTRA=()
    while [ $# -gt 0 ]; do
        case "$1" in
            --shards) N=${2:-}; shift 2 || die "--shards needs a value" ;;
            --tasks) TASKS=${2:-}; shift 2 || die "--tasks needs a value" ;;
            --cpus) CPUS=${2:-}; shift 2 || die "--cpus needs a value" ;;
            --time) TIME=${2:-}; shift 2 || die "--time needs a value" ;;
            --full) EXTRA+=(--full); shift ;;
            -*) die "unknown option $1 (allowed: --shards N --tasks LIST --cpus C --time T --full)" ;;
            *) [ -z "$SPEC" ] || die "one spec only (got $SPEC and $1)"; SPEC=$1; shift ;;
        esac
    done
    [ -n "$SPEC" ] || die "usage: scripts/slurm_sweep.sh --shards N [--tasks LIST] [--cpus C] [--time T] SPEC.toml [--full]"
    is_count "$N" || die "--shards: \`$N\` is not a shard count (an integer ≥ 1)"
    [ -n "$TASKS" ] || TASKS="0-$((N - 1))"
    [[ "$TASKS" =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*(%[0-9]+)?$ ]] ||
        die "--tasks: \`$TASKS\` is not a task list such as 0-15, 3 or 1,4-6"
    for t in $(echo "${TASKS%%%*}" | tr ',-' '  '); do
        [ "$((10#$t))" -lt "$N" ] || die "--tasks: task $t is not a shard of $N (allowed 0-$((N - 1)))"
    done
    command -v sbatch >/dev/null || die "sbatch not found: this submits to SLURM (scripts/slurm_cluster.sh starts a one-node cluster)"
    if [ -z "$CPUS" ]; then
        CPUS=$(sinfo -h -o '%c' 2>/dev/null | tr -d '+' | sort -n | head -1)
        is_count "$CPUS" || die "--cpus: sinfo gave no CPU count; give --cpus C"
    fi
    is_count "$CPUS" || die "--cpus: \`$CPUS\` is not a CPU count (an integer ≥ 1)"
    BIN=${SHALLOWBOX:-./target/release/shallowbox}
    [ -x "$BIN" ] || die "$BIN not found: run cargo build --release (or set SHALLOWBOX)"
    BIN=$(realpath "$BIN")
    [ -f "$SPEC" ] || die "spec $SPEC not found"
    SPEC=$(realpath "$SPEC")
    "$BIN" sweep "$SPEC" "${EXTRA[@]}" --check >&2 || die "spec refused (above); nothing submitted"
    MERGED=$("$BIN" sweep "$SPEC" "${EXTRA[@]}" --print-out)
    JOB=$(sbatch --parsable --array="$TASKS" --cpus-per-task="$CPUS" --time="$TIME" \
        --chdir="$PWD" --output="$PWD/slurm-%A_%a.out" \
        --export="ALL,SHALLOWBOX_SHARDS=$N,SHALLOWBOX=$BIN" "$0" "$SPEC" "${EXTRA[@]}")
    JOB=${JOB%%;*}
    echo "submitted job $JOB: tasks $TASKS of $N shards, $CPUS CPUs each; merged into $MERGED by the last" >&2
    echo "$JOB"
    exit 0
fi

# ---- one array task: shard K of N ----
SPEC=${1:?usage: scripts/slurm_sweep.sh --shards N SPEC.toml [--full]}
shift
EXTRA=()
for a in "$@"; do
    [ "$a" = "--full" ] || die "unknown argument $a (allowed: --full)"
    EXTRA+=(--full)
done
N=${SHALLOWBOX_SHARDS:-}
is_count "$N" || die "SHALLOWBOX_SHARDS=\`$N\`: submit with scripts/slurm_sweep.sh --shards N (or export SHALLOWBOX_SHARDS=N), the shard count is not taken from the array size"
K=$SLURM_ARRAY_TASK_ID
[ "$K" -lt "$N" ] || die "array task $K is not a shard of $N (allowed 0-$((N - 1)))"
BIN=${SHALLOWBOX:-${SLURM_SUBMIT_DIR:-.}/target/release/shallowbox}
THREADS=${SLURM_CPUS_PER_TASK:-1}

"$BIN" sweep "$SPEC" "${EXTRA[@]}" --shard "$K/$N" --threads "$THREADS" --quiet

# the merged CSV as the binary names it; shard k is PREFIX.shard-k-of-N.csv next to it
MERGED=$("$BIN" sweep "$SPEC" "${EXTRA[@]}" --print-out)
PREFIX=${MERGED%.csv}
SHARDS=()
for k in $(seq 0 $((N - 1))); do SHARDS+=("$PREFIX.shard-$k-of-$N.csv"); done

# whoever finds every shard finished merges (the lock makes that one task on a shared file system)
(
    flock 9
    fresh=0
    for s in "${SHARDS[@]}"; do
        if [ ! -f "$s" ] || [ -e "$s.partial" ]; then
            echo "shard $K of $N done; $s not finished yet, its task merges" >&2
            exit 0
        fi
        [ "$MERGED" -nt "$s" ] || fresh=1
    done
    if [ "$fresh" = 0 ]; then
        echo "shard $K of $N done; $MERGED is already merged from these shards" >&2
        exit 0
    fi
    "$BIN" merge "${SHARDS[@]}" --out "$MERGED" --spec "$SPEC" "${EXTRA[@]}"
    rm -f "$PREFIX.merge.lock"
) 9> "$PREFIX.merge.lock"
