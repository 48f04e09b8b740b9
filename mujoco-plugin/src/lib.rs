//! `libtrilimb_mujoco_plugin.so`: registers the passive-force plugin
//! `trilimb.muscles` with MuJoCo when MuJoCo loads it
//! (`mujoco.mj_loadPluginLibrary(path)` in Python, or the `mujoco_plugin`
//! folder beside MuJoCo's `simulate`), so that the MJCF `trilimb export
//! --format mjcf` writes moves with its muscles (docs/backends.md,
//! "Exporting the limb"). Build it with
//! `cargo build --release -p trilimb-mujoco-plugin --features mujoco`.
//!
//! The forces are the mujoco engine's own (`trilimb_backends::mujoco`,
//! `register_plugin`); this crate only runs the registration when the
//! library is loaded, as MuJoCo's own plugins do (`mjPLUGIN_LIB_INIT`).

#[cfg(feature = "mujoco")]
#[used]
#[unsafe(link_section = ".init_array")]
static REGISTER: extern "C" fn() = {
    extern "C" fn register() {
        // A panic must not unwind out of a library constructor.
        let _ = std::panic::catch_unwind(trilimb_backends::mujoco::register_plugin);
    }
    register
};
