#!/usr/bin/env bash
# patch_deps.sh: applies our minimal patches to the pinned crates.io releases, into target/patched/.
# For every directory patches/CRATE/ the registry source of CRATE (at the version Cargo.lock pins) is
# copied to target/patched/CRATE and patches/CRATE/*.patch (unified diffs, paths a/... b/... from the
# crate root) are applied in file-name order. The project holds only those diffs, never the crate.
# Idempotent: a stamp of the patches' checksums skips the work when nothing changed.
# Usage: bash launch_scripts/patch_deps.sh        (prints nothing on success but one line per crate)
# launch_scripts/cargo_patched.sh uses the result; see README "Patched dependencies".
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
OUT="$ROOT/target/patched"
mkdir -p "$OUT"

locked_version() {  # $1 crate: the one version Cargo.lock pins from crates.io
    awk -v name="$1" '
        $0 == "[[package]]" { n = ""; v = "" }
        $1 == "name" { gsub(/"/, "", $3); n = $3 }
        $1 == "version" { gsub(/"/, "", $3); v = $3 }
        $1 == "source" && n == name && $3 ~ /registry/ { print v }
    ' Cargo.lock | sort -u
}

registry_source() {  # $1 crate $2 version: the unpacked registry directory, fetched if missing
    local dir
    dir="$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/"$1-$2" 2>/dev/null | head -n 1 || true)"
    if [ -z "$dir" ]; then
        cargo fetch --locked >&2
        dir="$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/"$1-$2" 2>/dev/null | head -n 1 || true)"
    fi
    [ -n "$dir" ] || { echo "patch_deps.sh: no registry source for $1 $2 after cargo fetch" >&2; exit 1; }
    printf '%s\n' "$dir"
}

for pdir in "$ROOT"/patches/*/; do
    crate="$(basename "$pdir")"
    version="$(locked_version "$crate")"
    case "$version" in
        "") echo "patch_deps.sh: Cargo.lock pins no crates.io $crate" >&2; exit 1 ;;
        *$'\n'*) echo "patch_deps.sh: Cargo.lock pins several $crate versions: $version" >&2; exit 1 ;;
    esac
    shopt -s nullglob
    patches=("$pdir"*.patch)
    shopt -u nullglob
    [ "${#patches[@]}" -gt 0 ] || continue
    stamp="$crate $version $(cat "${patches[@]}" | sha256sum | cut -d' ' -f1)"
    dest="$OUT/$crate"
    if [ -f "$dest/.cloth_sim_patched" ] && [ "$(cat "$dest/.cloth_sim_patched")" = "$stamp" ]; then
        continue
    fi
    src="$(registry_source "$crate" "$version")"
    tmp="$OUT/.$crate.tmp"
    rm -rf "$tmp"
    cp -R "$src" "$tmp"
    chmod -R u+w "$tmp"
    for p in "${patches[@]}"; do
        if ! patch -d "$tmp" -p1 --forward --no-backup-if-mismatch --quiet < "$p"; then
            echo "patch_deps.sh: $p does not apply to $crate $version" >&2
            rm -rf "$tmp"
            exit 1
        fi
    done
    printf '%s\n' "$stamp" > "$tmp/.cloth_sim_patched"
    # Swap in whole: a build never sees a half-patched copy.
    rm -rf "$dest"
    mv "$tmp" "$dest"
    echo "patch_deps.sh: $crate $version + ${#patches[@]} patch(es) -> target/patched/$crate" >&2
done
