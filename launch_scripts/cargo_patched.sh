#!/usr/bin/env bash
# cargo_patched.sh: runs cargo with our patched dependencies (patches/CRATE/*.patch applied by
# launch_scripts/patch_deps.sh into target/patched/CRATE).
# Usage: bash launch_scripts/cargo_patched.sh build --release --locked --bins
#        bash launch_scripts/cargo_patched.sh test --release --locked --test NAME
# The copies replace the crates.io releases through cargo's `paths` override, which keeps the
# dependency graph and Cargo.lock exactly as committed (a `[patch]` would rewrite the lock file),
# so `--locked` builds work. Plain `cargo build` stays possible and builds the unpatched crates;
# README "Patched dependencies" says what that costs.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/launch_scripts/patch_deps.sh"
overrides=""
for pdir in "$ROOT"/patches/*/; do
    crate="$(basename "$pdir")"
    # A directory without patches (patch_deps.sh skips it) must not reuse an old copy.
    compgen -G "$pdir*.patch" > /dev/null || continue
    [ -f "$ROOT/target/patched/$crate/.cloth_sim_patched" ] || continue
    overrides="$overrides${overrides:+, }\"$ROOT/target/patched/$crate\""
done
cd "$ROOT"
exec cargo --config "paths = [$overrides]" "$@"
