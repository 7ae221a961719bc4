#!/usr/bin/env bash
# The performance table of README, measured on this machine with the commands the table names.
#
#   scripts/performance.sh [--rounds K] [--criterion] [--full]
#
# Prints one markdown row per figure. Repeated measurements are interleaved (round 1 of every
# command, then round 2, ...) so that a change of load on a shared machine hits all of them
# alike; rates are medians over the rounds (default K = 5 for impact rates, 3 for maps).
#   --criterion  also the criterion benches (impacts, edmd, continuation: several minutes)
#   --full       also the slow rows: the confirmed β panels (~25 CPU-minutes) and the memory of
#                a 2000 × 2000 map (stopped after 30 s, then resumed for 15 s)
# Needs GNU time at /usr/bin/time for CPU time and peak memory (without it, wall time only).
# Outputs go to a temporary directory; results/ is left as it is.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=5
CRIT=0
FULL=0
while [[ $# -gt 0 ]]; do
    case $1 in
        --rounds) ROUNDS=$2; shift 2 ;;
        --criterion) CRIT=1; shift ;;
        --full) FULL=1; shift ;;
        *) echo "unknown option $1 (allowed: --rounds K, --criterion, --full)" >&2; exit 2 ;;
    esac
done
[[ $ROUNDS =~ ^[1-9][0-9]*$ ]] || { echo "--rounds must be a positive integer, got $ROUNDS" >&2; exit 2; }
MAP_ROUNDS=$(( ROUNDS < 3 ? ROUNDS : 3 ))
cargo build --release -q --bin shallowbox --examples
SB=target/release/shallowbox
EX=target/release/examples
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
GNU_TIME=0; [[ -x /usr/bin/time ]] && /usr/bin/time -f x true 2>/dev/null && GNU_TIME=1

median() { sort -g | awk '{a[NR]=$1} END {if (NR==0) print "nan"; else if (NR%2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }
range() { sort -g | awk 'NR==1{lo=$1} {hi=$1} END {printf "%s–%s", lo, hi}'; }
row() { printf '| %s | `%s` | %s |\n' "$1" "$2" "$3"; }
# run a command under GNU time: appends "wall cpu rss_kb" to file $1
timed() {
    local out=$1; shift
    if [[ $GNU_TIME == 1 ]]; then
        /usr/bin/time -f '%e %U %S %M' -o "$TMP/t" "$@" >/dev/null 2>"$TMP/err" || { cat "$TMP/err" >&2; return 1; }
        awk '{printf "%s %.2f %s\n", $1, $2 + $3, $4}' "$TMP/t" >>"$out"
    else
        local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null 2>"$TMP/err" || { cat "$TMP/err" >&2; return 1; }
        t1=$(date +%s.%N); echo "$(echo "$t1 - $t0" | bc) nan nan" >>"$out"
    fi
}
col() { awk -v c="$1" '{print $c}' "$2"; }

echo "machine: $(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ //'), $(nproc) cores"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo '| what | command | measured |'
echo '|---|---|---|'

# impacts per second at the bench point, one core
for r in $(seq "$ROUNDS"); do
    for c in parabolic parabolic02 sine; do
        n=$([[ $c == sine ]] && echo 1000000 || echo 3000000)
        "$EX/count_evals" "$c" "$n" | sed -n 's/.*(\([0-9.]*\) M\/s).*/\1/p' >>"$TMP/ce.$c"
    done
done
row "parabolic impacts/s, β = ½ (median of $ROUNDS)" "count_evals parabolic 3000000" "$(median <"$TMP/ce.parabolic") M/s"
row "parabolic impacts/s, β = 0.2" "count_evals parabolic02 3000000" "$(median <"$TMP/ce.parabolic02") M/s"
row "sine impacts/s" "count_evals sine 1000000" "$(median <"$TMP/ce.sine") M/s"
# one trajectory's bound at the parabolic bench point: the bare chain of roots and rebounds
"$EX/latency_floor" >"$TMP/floor"
fastest() { sed -n "s/^$1: fastest \([0-9.]*\) M\/s.*/\1/p" "$TMP/floor"; }
row "parabolic bench point: bare bouncer, the solver through Bouncer (fastest of 15 rounds)" "latency_floor" \
    "$(fastest 'bare bouncer') and $(fastest 'through Bouncer') M/s"

# regime maps, all cores
for r in $(seq "$MAP_ROUNDS"); do
    for m in azeta_sine azeta_parabolic05; do
        timed "$TMP/map.$m" "$SB" map "maps/$m.toml" --fresh --out "$TMP/$m"
    done
done
for m in azeta_sine azeta_parabolic05; do
    row "map $m ($MAP_ROUNDS runs)" "shallowbox map maps/$m.toml --fresh" \
        "$(col 1 "$TMP/map.$m" | range) s wall, $(col 2 "$TMP/map.$m" | range) CPU-s, $(col 3 "$TMP/map.$m" | sort -g | tail -1) kB peak RSS"
done
timed "$TMP/map.panels" "$SB" map maps/azeta_beta_panels.toml --fresh --out "$TMP/panels"
row "nine β panels, 300 × 300" "shallowbox map maps/azeta_beta_panels.toml --fresh" \
    "$(col 1 "$TMP/map.panels") s wall, $(col 2 "$TMP/map.panels") CPU-s, $(col 3 "$TMP/map.panels") kB"

# λ₁ to a 1% standard error
for r in $(seq 9); do
    t0=$(date +%s%N)
    "$SB" classify --profile parabolic --beta 0.1 --amp 0.3 --zeta 3 >/dev/null
    echo "$(( ($(date +%s%N) - t0) / 1000 ))" >>"$TMP/lyap"
done
row "λ₁ to 1% standard error (median of 9)" "shallowbox classify --profile parabolic --beta 0.1 --amp 0.3 --zeta 3" \
    "$(awk '{print $1/1000}' "$TMP/lyap" | median) ms wall"

# EDMD: events per second (best of 3 repeats) and the share of stale pair events
for c in fig5 sine n1e4 n1e5 crystal anchor0.1 anchor0.3; do
    ev=$([[ $c == n1e5 ]] && echo 1000000 || echo 2000000)
    line=$("$EX/edmd_profile" "$c" "$ev" 3)
    rate=$(sed -n 's/.* = \([0-9.]*\) M\/s.*/\1/p' <<<"$line")
    stale=$(awk '{for (i=1;i<=NF;i++) if ($i=="stale") s=$(i+1); for (i=1;i<=NF;i++) if ($i=="events" && $(i+1)=="in") e=$(i-1)} END {printf "%.1f", 100*s/e}' <<<"$line")
    row "EDMD $c: events/s, one core; stale pair events" "edmd_profile $c $ev 3" "$rate M/s; stale $stale% of popped events"
done

# the edmd command at 10⁴ grains (rate as it runs) and its memory at 10⁵ grains
"$SB" edmd maps/scene_square_1e4.toml --out "$TMP/e4" --quiet --fresh >/dev/null 2>&1
row "EDMD command, 10⁴ grains" "shallowbox edmd maps/scene_square_1e4.toml" \
    "$(python3 -c 'import json, sys
d = json.load(open(sys.argv[1]))
print("%.2f M events/s (%.3g events)" % (d["events_per_second"] / 1e6, d["events"]))' "$TMP/e4/summary.json")"
sed -e 's/^periods = .*/periods = 1.0/' -e 's/^warmup = .*/warmup = 0.0/' maps/scene_square_1e5.toml >"$TMP/s1e5.toml"
timed "$TMP/mem" "$SB" edmd "$TMP/s1e5.toml" --out "$TMP/e5" --quiet --fresh
row "EDMD memory, 10⁵ grains, one period" "shallowbox edmd (scene_square_1e5, periods = 1, warmup = 0)" \
    "$(col 3 "$TMP/mem") kB peak RSS, $(awk '{printf "%.0f", $3*1024/1e5}' "$TMP/mem") B per grain, $(col 1 "$TMP/mem") s wall"

if [[ $FULL == 1 ]]; then
    timed "$TMP/map.conf" "$SB" map maps/azeta_beta_panels_confirmed.toml --fresh --out "$TMP/conf"
    row "nine β panels, confirmed" "shallowbox map maps/azeta_beta_panels_confirmed.toml --fresh" \
        "$(col 1 "$TMP/map.conf") s wall, $(col 2 "$TMP/map.conf") CPU-s, $(col 3 "$TMP/map.conf") kB"
    if [[ $GNU_TIME == 1 ]]; then
        sed -e 's/^n = 400/n = 2000/' -e 's/^min = 0.0$/min = 0.002/' maps/azeta_parabolic05.toml >"$TMP/big.toml"
        for pass in fresh resume; do
            flag=$([[ $pass == fresh ]] && echo --fresh || echo "")
            secs=$([[ $pass == fresh ]] && echo 30 || echo 15)
            # stopped by SIGINT, as a user would: the map keeps its finished rows to resume from
            /usr/bin/time -f '%M' -o "$TMP/big.$pass" timeout -s INT "$secs" "$SB" map "$TMP/big.toml" $flag --out "$TMP/big" >/dev/null 2>&1 || true
        done
        row "2000 × 2000 map memory" "(map of n = 2000, stopped, resumed)" \
            "$(tail -1 "$TMP/big.fresh") kB running, $(tail -1 "$TMP/big.resume") kB resuming"
    else
        row "2000 × 2000 map memory" "(map of n = 2000, stopped, resumed)" "not measured: needs GNU time at /usr/bin/time"
    fi
fi
echo
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"

if [[ $CRIT == 1 ]]; then
    echo
    for b in impacts edmd continuation; do
        cargo bench -q --bench "$b" 2>/dev/null | grep -E '^[a-z].*|time:|thrpt:' || true
    done
fi
