#!/usr/bin/env bash
# build.sh: the release binaries (cloth_node, cloth_replay, cloth_bench) into target/release/, built
# against our patched rustdds (patches/rustdds/*.patch, applied by patch_deps.sh into target/patched/).
# Usage: bash launch_scripts/build.sh [extra cargo build args...]
# These are the binaries README's commands run. Cargo.lock stays as committed (--locked).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
exec bash "$ROOT/launch_scripts/cargo_patched.sh" build --release --locked --bins "$@"
