//! No build step: the script exists for its build-dependency (Cargo.toml's `syn`), which
//! gives the binary's build the host features the workspace's tests build with.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
}
