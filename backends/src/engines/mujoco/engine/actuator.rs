//! One joint driven by two of MuJoCo's own muscle actuators, instead of
//! trilimb's muscles: for asking whether co-contraction still adds damping,
//! and asymmetry still makes the joint bistable, under MuJoCo's
//! piecewise-quadratic force–length and force–velocity curves. This is a
//! different muscle model: what it gives is a finding, not a conformance
//! test.
//!
//! Each muscle is a `general` actuator with MuJoCo's muscle gain and bias
//! (`gaintype`/`biastype="muscle"`) and no activation dynamics
//! (`dyntype="none"`, so `ctrl` is the activation), on the joint with gear
//! `±r` (the flexor `+r`, the extensor `−r`: `τ = r (F_B − F_A)` for
//! tensions). Its normalised length is `ℓ = x / x0` in the muscle's own
//! coordinate `x` (docs/model.md §1: `x_A = θ`, `x_B = 2π − θ`), so that its
//! optimum sits where the Voigt muscle's does: `range = [xmin/x0, xmax/x0]`
//! over `lengthrange = ±r (x − π)` at the range's ends. `force` is `Fmax`;
//! MuJoCo's other muscle parameters keep their defaults (`lmin` 0.5, `lmax`
//! 1.6, `vmax` 1.5 `L0`/s, `fpmax` 1.3, `fvmax` 1.2).

use super::Sim;
use crate::BackendError;
use mujoco_rs::mujoco_c::mj_forward;
use std::f64::consts::PI;
use std::fmt::Write;

/// A muscle's range and optimum in its own coordinate (rad), and its force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuscleGeometry {
    /// Optimal length `x0` (rad).
    pub x0: f64,
    /// Shortest length `xmin` (rad).
    pub xmin: f64,
    /// Longest length `xmax` (rad).
    pub xmax: f64,
    /// Peak isometric force `Fmax`.
    pub fmax: f64,
}

/// A joint of two MuJoCo muscle actuators, evaluated by MuJoCo's forward
/// dynamics.
pub struct ActuatorJoint {
    sim: Sim,
}

impl ActuatorJoint {
    /// The joint with flexor `a`, extensor `b` (each in its own coordinate)
    /// and moment arm `r` (m).
    pub fn new(a: MuscleGeometry, b: MuscleGeometry, r: f64) -> Result<Self, BackendError> {
        let mut s = String::from(
            "<mujoco model=\"actuator-joint\">\n  <compiler angle=\"radian\" autolimits=\"false\" inertiafromgeom=\"false\"/>\n  \
             <option gravity=\"0 0 0\"><flag contact=\"disable\" constraint=\"disable\"/></option>\n  <worldbody>\n    \
             <body name=\"link0\"><joint name=\"joint0\" type=\"hinge\" axis=\"0 0 1\"/>\
             <inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"1 1 1\"/></body>\n  </worldbody>\n  <actuator>\n",
        );
        for (name, m, gear) in [("A", a, r), ("B", b, -r)] {
            if !(m.x0 > 0.0 && m.xmin < m.xmax && m.fmax > 0.0) {
                return Err(BackendError::Engine {
                    engine: "mujoco",
                    problem: format!(
                        "muscle {name}: x0 > 0, xmin < xmax and Fmax > 0 are needed, not {m:?}"
                    ),
                });
            }
            // The actuator's length is gear · q, with q = θ − π = ±(x − π).
            let (l0, l1) = (r * (m.xmin - PI), r * (m.xmax - PI));
            let prm = format!(
                "{:e} {:e} {:e} 1 0.5 1.6 1.5 1.3 1.2",
                m.xmin / m.x0,
                m.xmax / m.x0,
                m.fmax
            );
            let _ = writeln!(
                s,
                "    <general name=\"{name}\" joint=\"joint0\" gear=\"{gear:e}\" dyntype=\"none\" gaintype=\"muscle\" \
                 biastype=\"muscle\" gainprm=\"{prm}\" biasprm=\"{prm}\" lengthrange=\"{l0:e} {l1:e}\" \
                 ctrllimited=\"true\" ctrlrange=\"0 1\"/>"
            );
        }
        s.push_str("  </actuator>\n</mujoco>\n");
        Ok(Self {
            sim: Sim::from_mjcf(&s)?,
        })
    }

    /// The opening torque `τ(θ, ω)` (N·m) under activations `[a_A, a_B]`.
    pub fn torque(&mut self, theta: f64, omega: f64, act: [f64; 2]) -> f64 {
        self.sim.set_state(&[theta], &[omega]);
        // SAFETY: the model has one joint and two actuators; its data is
        // the sim's own.
        unsafe {
            let d = &mut *self.sim.data;
            *d.ctrl = act[0];
            *d.ctrl.add(1) = act[1];
            mj_forward(self.sim.model.ffi(), self.sim.data);
            *(*self.sim.data).qfrc_actuator
        }
    }

    /// The joint's stiffness `−∂τ/∂θ` (N·m/rad) and damping `−∂τ/∂ω`
    /// (N·m·s/rad) at rest at `theta`, by central differences (step 1e-6).
    pub fn stiffness_and_damping(&mut self, theta: f64, act: [f64; 2]) -> (f64, f64) {
        let h = 1e-6;
        let k = -(self.torque(theta + h, 0.0, act) - self.torque(theta - h, 0.0, act)) / (2.0 * h);
        let d = -(self.torque(theta, h, act) - self.torque(theta, -h, act)) / (2.0 * h);
        (k, d)
    }
}
