#!/usr/bin/env bash
# Builds the `plume` command and installs it for a pipeline:
#
#   scripts/install-plume.sh [PREFIX]
#
# PREFIX (default /usr/local) gets bin/plume and lib/plume/libplume_oiio.so, the shim over
# OpenImageIO that `plume render` loads for environment maps that are not OpenEXR (it
# looks in ../lib/plume from its executable). The machine that runs it needs the runtime
# packages of OpenVDB and OpenImageIO (scripts/setup.sh installs their -dev packages).
set -euo pipefail
cd "$(dirname "$0")/.."

prefix=/usr/local
for a in "$@"; do
    case "$a" in
        -*) echo "install-plume: unknown option $a" >&2; exit 2 ;;
        *) prefix="$a" ;;
    esac
done

# The shim is built into oiio-sys's OUT_DIR; cargo names it in the build-script message.
out_dir=$(cargo build --release -p plume --message-format=json-render-diagnostics |
    grep '"reason":"build-script-executed"' | grep '/oiio-sys#' |
    sed -n 's/.*"out_dir":"\([^"]*\)".*/\1/p' | tail -1)
if [ -z "$out_dir" ] || [ ! -f "$out_dir/libplume_oiio.so" ]; then
    echo "install-plume: cargo did not report oiio-sys's libplume_oiio.so" >&2
    exit 1
fi
version=$(sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -1)
install -Dm755 target/release/plume "$prefix/bin/plume"
install -Dm755 "$out_dir/libplume_oiio.so" "$prefix/lib/plume/libplume_oiio.so"
echo "install-plume: plume $version in $prefix/bin, its OpenImageIO shim in $prefix/lib/plume"
