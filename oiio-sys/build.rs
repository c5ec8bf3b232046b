//! Builds the C++17 shim over Debian's OpenImageIO 2.4 into a shared library of its own,
//! `libplume_oiio.so` in `OUT_DIR`, linked against OpenImageIO, and generates Rust bindings
//! of its C header with `bindgen` that load it at run time (`libloading`).
//!
//! OpenImageIO drags about 250 shared libraries behind it (FFmpeg, GDAL, GStreamer, …):
//! linked into `plume`, loading them took every command 0.45 s and 130 MB before it did
//! anything (0.06 s and 35 MB without). Loaded on the first image that needs it, they cost
//! only the renders that read such a map. `scripts/setup.sh` installs
//! `libopenimageio-dev`.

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
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));

    let mut build = cc::Build::new();
    build
        .cpp(true)
        .std("c++17")
        .pic(true)
        .file(source)
        .include("shim")
        .include("/usr/include/Imath")
        .flag_if_supported("-Wno-deprecated-declarations")
        .opt_level(2);
    let objects = build.compile_intermediates();
    let library = out.join("libplume_oiio.so");
    let status = build
        .get_compiler()
        .to_command()
        .arg("-shared")
        .arg("-o")
        .arg(&library)
        .args(&objects)
        .args(["-lOpenImageIO", "-lOpenImageIO_Util"])
        .status()
        .expect("run the C++ compiler to link libplume_oiio.so");
    assert!(status.success(), "linking libplume_oiio.so failed");

    let bindings = bindgen::Builder::default()
        .header(header)
        .allowlist_function("po_.*")
        .allowlist_type("Po.*")
        .newtype_enum("PoStatus")
        .derive_default(true)
        .layout_tests(false)
        .dynamic_library_name("Shim")
        .dynamic_link_require_all(true)
        .generate()
        .expect("bindgen could not parse shim/plume_oiio.h (is libclang installed? run scripts/setup.sh)");
    bindings
        .write_to_file(out.join("bindings.rs"))
        .expect("cannot write bindings.rs into OUT_DIR");
}
