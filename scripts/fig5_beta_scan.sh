#!/usr/bin/env bash
# β scan of the Fig. 5 scene (results/fig5/beta_scan.csv): copies of maps/fig5_beta01.toml with
# only beta, periods = 2000, warmup = 500 and no snapshots changed; β = 0.1, 0.5, 0.75 come from
# the full 10⁴-period runs in results/fig5/beta*/ (run those first, see results/fig5/README.md).
# Usage: scripts/fig5_beta_scan.sh     (about 3 CPU-minutes; two runs at a time)
set -euo pipefail
cd "$(dirname "$0")/.."
# SHALLOWBOX: the binary to run (default: build this checkout); JOBS: runs at a time (default 2)
B=${SHALLOWBOX:-}
if [ -z "$B" ]; then
    cargo build --release --quiet
    B=target/release/shallowbox
fi
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
scan="0.2 0.3 0.4 0.6 0.7 0.8 0.9"
for b in $scan; do
    sed -e "s/^beta = .*/beta = $b/" -e "s/^periods = .*/periods = 2000.0/" -e "s/^warmup = .*/warmup = 500.0/" \
        -e "s/^snapshot_every = .*/snapshot_every = 0/" -e "s/^xyz_every = .*/xyz_every = 0/" \
        maps/fig5_beta01.toml > "$W/beta$b.toml"
done
printf '%s\n' $scan | xargs -P "${JOBS:-2}" -I{} sh -c "$B edmd $W/beta{}.toml --out $W/out{} --quiet > $W/log{} 2>&1"
row() { # beta periods warmup summary.json source
    python3 - "$@" <<'PY'
import json, sys
b, p, w, f, src = sys.argv[1:]
s = json.load(open(f))
print(f"{b},{int(float(p))},{int(float(w))},{s['mean_contrast']:.4f},{round(s['events'] / s['periods'])},{src}")
PY
}
out=results/fig5/beta_scan.csv
tmp=$out.partial
echo "beta,periods,warmup,mean_contrast,events_per_period,source" > "$tmp"
for b in 0.1 0.2 0.3 0.4 0.5 0.6 0.7 0.75 0.8 0.9; do
    case $b in
        0.1) row $b 10000 2000 results/fig5/beta01/summary.json maps/fig5_beta01.toml >> "$tmp" ;;
        0.5) row $b 10000 2000 results/fig5/beta05/summary.json maps/fig5_beta05.toml >> "$tmp" ;;
        0.75) row $b 10000 2000 results/fig5/beta075/summary.json maps/fig5_beta075.toml >> "$tmp" ;;
        *) row $b 2000 500 "$W/out$b/summary.json" scan >> "$tmp" ;;
    esac
done
mv "$tmp" "$out"
echo "wrote $out"
