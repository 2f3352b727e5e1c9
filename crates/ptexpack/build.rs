// intel_tex_2's prebuilt ISPC kernels (src/encode/bc.rs) call into the C++ runtime; Rust links
// with cc, which does not add libstdc++ by itself.
fn main() {
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if os == "linux" {
        println!("cargo:rustc-link-lib=stdc++");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
