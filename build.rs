//! Links the system's OpenBLAS (BLAS and LAPACK) for the `certified` feature: clarabel's PSD cones call them
//! through the `blas` and `lapack` FFI crates, which leave the library to the final link. Nothing is built or
//! downloaded (Debian: libopenblas-dev, libgfortran-12-dev).
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_CERTIFIED").is_some() {
        println!("cargo:rustc-link-lib=dylib=openblas");
    }
}
