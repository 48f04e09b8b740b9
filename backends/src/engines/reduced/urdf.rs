//! The reference's skeleton as a URDF: the chain of docs/model.md §4 with
//! each link's mass, centre of mass and inertia, each joint a revolute joint
//! about `z` with the range its angle is defined on. URDF has no muscles,
//! no gravity and no damping; the file's opening comment says what it
//! leaves out and how its coordinates map to trilimb's.
//!
//! Frames as the MuJoCo engine's MJCF has them (docs/backends.md, "MuJoCo"):
//! each link's frame at its proximal pivot, the link hanging along `−y` at
//! `q = 0` (`ψ_i = −π/2`), so that `q_i = θ_i − π` and `q̇_i = ω_i`; the
//! joint-space mass matrix and gravity torques of this file are then the
//! reference's ([`ReducedEquations::mass_matrix`](super::ReducedEquations::mass_matrix),
//! [`ReducedEquations::gravity_torques`](super::ReducedEquations::gravity_torques)),
//! which tests/export.rs checks with Pinocchio.

use crate::LimbModel;
use crate::export::xml_escape;
use std::f64::consts::PI;
use std::fmt::Write;

/// The URDF text of `model`, its robot called `name`.
pub(super) fn urdf(model: &LimbModel, name: &str) -> String {
    let [gx, gy] = model.gravity();
    let name = xml_escape(name);
    let mut s = String::new();
    // `{:e}` prints every f64 exactly (shortest round-trip form).
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n\
         <!-- The skeleton of trilimb's limb `{name}`, written by `trilimb export` as a\n     \
         URDF (docs/backends.md, \"Exporting the limb\"). URDF has no muscles: the limb's\n     \
         muscles, their paths and activations are not here. Nor has it gravity or\n     \
         damping: the model's gravity is\n     \
         ({gx:e}, {gy:e}, 0) m/s², its damping kf = {kf:e} N·s/m and\n     \
         kτ = {kt:e} N·m·s/rad on every link. Joint i's coordinate is\n     \
         q_i = θ_i − π, θ_i trilimb's joint angle (every link hangs straight down\n     \
         at q = 0; docs/model.md §4); its limits are the range θ_i is defined on\n     \
         (stated limits narrowed by the muscles' lengths), in q. Effort and\n     \
         velocity limits are URDF's required attributes: the limb has none. -->\n\
         <robot name=\"{name}\">\n  <link name=\"ground\"/>",
        kf = model.kf(),
        kt = model.ktau(),
    );
    let b = model.base_offset();
    let mut parent = String::from("ground");
    for (i, link) in model.links().iter().enumerate() {
        // The joint's place in its parent's frame: link 1's pivot is `b`
        // from its centre along the link (−c at the proximal tip, 0 at
        // the centre); each later pivot is the previous link's distal tip.
        let pos = match i {
            0 => 0.0,
            1 => -(model.links()[0].distal() - b),
            _ => -model.links()[i - 1].length,
        };
        let centre = if i == 0 { b } else { -link.com };
        let (lo, hi) = model.joint_range(i);
        let inertia = link.inertia;
        let _ = writeln!(
            s,
            "  <link name=\"link{i}\">\n    <inertial>\n      \
             <origin xyz=\"0 {centre:e} 0\" rpy=\"0 0 0\"/>\n      \
             <mass value=\"{m:e}\"/>\n      \
             <inertia ixx=\"{inertia:e}\" ixy=\"0\" ixz=\"0\" iyy=\"{inertia:e}\" iyz=\"0\" izz=\"{inertia:e}\"/>\n    \
             </inertial>\n  </link>\n  \
             <joint name=\"joint{i}\" type=\"revolute\">\n    \
             <parent link=\"{parent}\"/>\n    <child link=\"link{i}\"/>\n    \
             <origin xyz=\"0 {pos:e} 0\" rpy=\"0 0 0\"/>\n    \
             <axis xyz=\"0 0 1\"/>\n    \
             <limit lower=\"{lower:e}\" upper=\"{upper:e}\" effort=\"1e30\" velocity=\"1e30\"/>\n  \
             </joint>",
            m = link.mass,
            // Only I_zz acts in the plane; the other two, equal to it, make
            // a valid inertia for tools that check the triangle inequality.
            lower = lo - PI,
            upper = hi - PI,
        );
        parent = format!("link{i}");
    }
    s.push_str("</robot>\n");
    s
}
