//! Builds the C++17 shim over Debian's OpenVDB 10 with `cc` and generates the Rust
//! bindings of its C header with `bindgen`.
//!
//! OpenVDB ships no pkg-config file on Debian, so the libraries are named here:
//! `openvdb`, and `tbb` and `Imath-3_1`, which the default linker does not resolve
//! through libopenvdb. `scripts/setup.sh` installs the packages.

use std::env;
use std::path::PathBuf;

fn main() {
    let header = "shim/plume_vdb.h";
    let source = "shim/plume_vdb.cpp";
    println!("cargo:rerun-if-changed={header}");
    println!("cargo:rerun-if-changed={source}");

    if !std::path::Path::new("/usr/include/openvdb/openvdb.h").exists() {
        println!(
            "cargo:warning=OpenVDB headers not found in /usr/include/openvdb: run `bash scripts/setup.sh` (installs libopenvdb-dev, libboost-dev, libclang-dev)"
        );
    }

    // Line tables only when the profile wants debug info, as Cargo's `line-tables-only`
    // does for the Rust side: full DWARF of OpenVDB's templates made a 44 MB object (12 MB
    // with -g1) that slowed its compile and every link of a binary holding it.
    let debug = env::var("DEBUG").is_ok_and(|d| d != "false");
    cc::Build::new()
        .cpp(true)
        .debug(false)
        .flags(if debug { &["-g1"][..] } else { &[] })
        .std("c++17")
        .file(source)
        .include("shim")
        .include("/usr/include/Imath")
        // OpenVDB's headers are noisy under -Wall; the shim itself is kept warning-free.
        .flag_if_supported("-Wno-deprecated-declarations")
        .flag_if_supported("-Wno-unused-parameter")
        .opt_level(2)
        .compile("plume_vdb_shim");

    for lib in ["openvdb", "tbb", "Imath-3_1"] {
        println!("cargo:rustc-link-lib=dylib={lib}");
    }

    let bindings = bindgen::Builder::default()
        .header(header)
        .allowlist_function("pv_.*")
        .allowlist_type("Pv.*")
        .newtype_enum("PvStatus")
        .newtype_enum("PvValueKind")
        .newtype_enum("PvMetaKind")
        .derive_default(true)
        .layout_tests(false)
        .generate()
        .expect("bindgen could not parse shim/plume_vdb.h (is libclang installed? run scripts/setup.sh)");
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    bindings
        .write_to_file(out.join("bindings.rs"))
        .expect("cannot write bindings.rs into OUT_DIR");
}
