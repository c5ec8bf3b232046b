#!/usr/bin/env bash
# Installs what plume needs to build and test on Debian 12, idempotently: only the
# packages that are missing are installed (run as root, or with sudo available).
#
#   libopenvdb-dev    OpenVDB 10 headers and library (vdb-sys links it)
#   libboost-dev      Boost headers, which OpenVDB's headers include (the -dev package
#                     does not depend on it)
#   libopenimageio-dev OpenImageIO 2.4 headers and library (oiio-sys's shim links it, loaded
#                     on first use: environment maps in .hdr, TIFF, PNG, …; the tests'
#                     second reader of plume's EXRs)
#   libclang-dev      a loadable libclang for bindgen
#   g++               the C++17 compiler the cc crate drives
#   libopenvdb-tools  vdb_print, the independent oracle of the tests
#   openexr           exrheader, the reference library's view of the EXRs plume writes
#   pkg-config        the C ABI's tests link their C hosts through plume.pc
#   valgrind          one C host run under memcheck in the tests
set -euo pipefail

packages=(libopenvdb-dev libboost-dev libopenimageio-dev libclang-dev g++ libopenvdb-tools openexr pkg-config valgrind)

missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done

if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${missing[*]}"
    sudo=()
    if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null || { echo "setup: need root (or sudo) to install ${missing[*]}" >&2; exit 1; }
        sudo=(sudo)
    fi
    export DEBIAN_FRONTEND=noninteractive
    "${sudo[@]}" apt-get update -qq
    "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
    echo "setup: Debian packages present (${packages[*]})"
fi

if ! command -v cargo >/dev/null; then
    echo "setup: cargo not found: install a Rust toolchain (rustup, Rust ≥ 1.85) and put ~/.cargo/bin on PATH" >&2
    exit 1
fi
