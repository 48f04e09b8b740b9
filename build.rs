//! The `mujoco` feature: link the MuJoCo library scripts/setup-mujoco.sh
//! puts in `MUJOCO_DYNAMIC_LINK_DIR` (.cargo/config.toml), found at run
//! time through the binaries' rpath (mujoco-rs sets none). The stamp's
//! build facts are trilimb-commands' (commands/build.rs).

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let dir = std::env::var("MUJOCO_DYNAMIC_LINK_DIR").unwrap_or_default();
    if !std::path::Path::new(&dir).join("libmujoco.so").is_file() {
        println!(
            "cargo::error=the `mujoco` feature needs MuJoCo 3.17.0 in {dir}: run `bash scripts/setup-mujoco.sh` first"
        );
        return;
    }
    println!("cargo:rerun-if-changed={dir}/libmujoco.so");
    println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
}
