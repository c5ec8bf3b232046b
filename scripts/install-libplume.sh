#!/usr/bin/env bash
# Builds libplume (the C ABI) and installs it for host renderers:
#
#   scripts/install-libplume.sh [PREFIX] [--vdb]
#
# PREFIX (default /usr/local) gets lib/libplume.so, lib/libplume.a, include/plume.h and
# lib/pkgconfig/plume.pc (shared) and plume-static.pc (static). --vdb builds with `.vdb` support (plume_volume_open_vdb), which
# links OpenVDB; without it the library opens `.plume` assets only and needs no OpenVDB.
# Then: cc host.c $(pkg-config --cflags --libs plume)
#   or: cc host.c $(pkg-config --static --cflags --libs plume-static)   (libplume.a)
set -euo pipefail
cd "$(dirname "$0")/.."

prefix=/usr/local
features=()
vdb_libs=""
for a in "$@"; do
    case "$a" in
        --vdb) features=(--features vdb); vdb_libs="-lopenvdb -ltbb -lImath-3_1 -lstdc++" ;;
        -*) echo "install-libplume: unknown option $a" >&2; exit 2 ;;
        *) prefix="$a" ;;
    esac
done

cargo build --release -p plume-capi "${features[@]}"
version=$(sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -1)
install -Dm644 target/release/libplume.a "$prefix/lib/libplume.a"
install -Dm755 target/release/libplume.so "$prefix/lib/libplume.so"
install -Dm644 capi/include/plume.h "$prefix/include/plume.h"
mkdir -p "$prefix/lib/pkgconfig"
for variant in plume plume-static; do
    libs='-L${libdir} -lplume'
    [ "$variant" = plume-static ] && libs='${libdir}/libplume.a'
    sed -e "s|@PREFIX@|$prefix|" -e "s|@LIBDIR@|\${prefix}/lib|" -e "s|@INCLUDEDIR@|\${prefix}/include|" \
        -e "s|@VERSION@|$version|" -e "s|@VDB_LIBS@|$vdb_libs|" -e "s|@LIBS@|$libs|" \
        capi/plume.pc.in >"$prefix/lib/pkgconfig/$variant.pc"
done
echo "install-libplume: libplume $version${vdb_libs:+ (with .vdb support)} in $prefix"
