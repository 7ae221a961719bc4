#!/usr/bin/env bash
# Regenerate every single-grain figure in results/ from the specs in maps/.
# Usage: scripts/single_grain_figures.sh        (about 5 CPU-minutes on the 2-core machine)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
B=target/release/shallowbox
for s in azeta_small_ci azeta_sine azeta_parabolic05 azeta_beta_panels; do
    $B map "maps/$s.toml" --fresh
done
$B map maps/azeta_sine.toml --palette rich --out results/maps/azeta_sine_rich --fresh
$B bifurcation maps/fig2_left.toml --out results/fig2/left
$B bifurcation maps/fig2_right.toml --out results/fig2/right
$B trace maps/fig3_traces.toml --out results/fig3/traces
$B validate maps/validate_beta_half.toml --out results/validate/beta_half
$B bifurcation maps/validate_beta_half.toml --out results/validate/bifurcation
