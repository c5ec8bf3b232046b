//! Builds the C++17 shim over Debian's OpenImageIO 2.4 with `cc` and generates the Rust
//! bindings of its C header with `bindgen`. `scripts/setup.sh` installs
//! `libopenimageio-dev`, whose pkg-config file names the libraries.

use std::env;
use std::path::PathBuf;

fn main() {
    let header = "shim/plume_oiio.h";
    let source = "shim/plume_oiio.cpp";
    println!("cargo:rerun-if-changed={header}");
    println!("cargo:rerun-if-changed={source}");

    if !std::path::Path::new("/usr/include/OpenImageIO/imageio.h").exists() {
        println!(
            "cargo:warning=OpenImageIO headers not found in /usr/include/OpenImageIO: run `bash scripts/setup.sh` (installs libopenimageio-dev)"
        );
    }

    cc::Build::new()
        .cpp(true)
        .std("c++17")
        .file(source)
        .include("shim")
        .include("/usr/include/Imath")
        .flag_if_supported("-Wno-deprecated-declarations")
        .opt_level(2)
        .compile("plume_oiio_shim");

    for lib in ["OpenImageIO", "OpenImageIO_Util"] {
        println!("cargo:rustc-link-lib=dylib={lib}");
    }

    let bindings = bindgen::Builder::default()
        .header(header)
        .allowlist_function("po_.*")
        .allowlist_type("Po.*")
        .newtype_enum("PoStatus")
        .derive_default(true)
        .layout_tests(false)
        .generate()
        .expect("bindgen could not parse shim/plume_oiio.h (is libclang installed? run scripts/setup.sh)");
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    bindings
        .write_to_file(out.join("bindings.rs"))
        .expect("cannot write bindings.rs into OUT_DIR");
}
