// intel_tex_2's prebuilt ISPC kernels (src/encode/bc.rs) call into the C++ runtime; Rust links
// with cc, which does not add libstdc++ by itself.
//
// The atlas stage's xatlas (src/atlas/) is compiled here from vendor/xatlas/ (xatlas-rs 0.1.3's
// copy with speed-ups that keep its output, vendor/xatlas/README.md), with the flags xatlas-rs's
// own build script used, so that the library computes what it computed there: C++11, NDEBUG,
// no debug info, -O3 whatever the profile (its float results are the same at any level, and a
// debug build's unwrap would be slow).
fn main() {
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    cc::Build::new()
        .cpp(true)
        .file("vendor/xatlas/xatlas.cpp")
        .flag("-std=c++11")
        .cpp_link_stdlib("stdc++")
        .debug(false)
        .opt_level(3)
        .define("NDEBUG", None)
        // The library's own ~20 warnings (deprecated copies, maybe-uninitialized) are not ours.
        .warnings(false)
        .extra_warnings(false)
        .flag_if_supported("-w")
        .compile("xatlas");
    if os == "linux" {
        println!("cargo:rustc-link-lib=stdc++");
    }
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=vendor/xatlas/xatlas.cpp");
    println!("cargo:rerun-if-changed=vendor/xatlas/xatlas.h");
}
