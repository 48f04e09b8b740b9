//! The MuJoCo engine itself (built with the cargo feature `mujoco`).

mod actuator;
mod callback;
mod xml;

pub use actuator::{ActuatorJoint, MuscleGeometry};
pub use xml::Integrator;

use crate::engines::{Capabilities, Joints, Setting, Stepping};
use crate::path::PathKind;
use crate::record::{Observation, Recorder, RestWatch, held_samples};
use crate::{
    Backend, BackendError, Cost, LimbModel, LimbState, ReducedEquations, Run, RunStatus,
    StateVariable, Trajectory,
};
use callback::{Forces, Scope};
use mujoco_rs::mujoco_c::{mj_deleteData, mj_makeData, mj_step, mjData, mjModel, mjtWarning};
use mujoco_rs::wrappers::MjModel;
use std::f64::consts::PI;
use std::time::Instant;

/// The MuJoCo library trilimb binds (and the wheel scripts/setup-mujoco.sh
/// installs).
pub const MUJOCO_VERSION: &str = "3.17.0";

/// The MuJoCo backend with one of its integrators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mujoco {
    /// The integrator (RK4 by default).
    pub integrator: Integrator,
}

impl Default for Mujoco {
    fn default() -> Self {
        Self {
            integrator: Integrator::Rk4,
        }
    }
}

impl Backend for Mujoco {
    fn name(&self) -> &'static str {
        super::REGISTRATION.name
    }

    fn capabilities(&self) -> Capabilities {
        static SETTINGS: [Setting; 1] = [Setting {
            key: "integrator",
            choices: &["rk4", "euler", "implicit", "implicitfast"],
            default: "rk4",
            range: None,
        }];
        Capabilities {
            stepping: Stepping::FixedStep,
            muscle_state: false,
            joints: Joints::Exact,
            settings: &SETTINGS,
            static_optimization: false,
            // A pair's torque comes from trilimb's pair, every spanning
            // muscle's from MuJoCo's own tendon (fixed or spatial), read in
            // the passive callback.
            paths: &PathKind::ALL,
        }
    }

    fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError> {
        self.check(model, run)?;
        simulate(model, run, self.integrator)
    }

    fn check(&self, model: &LimbModel, run: &Run) -> Result<(), BackendError> {
        run.validate_fixed_step(model)?;
        // MuJoCo refuses a moving body lighter than its floor mjMINVAL.
        for (i, link) in model.links().iter().enumerate() {
            for (what, value) in [("mass", link.mass), ("inertia", link.inertia)] {
                if value <= 1e-15 {
                    return Err(BackendError::InvalidParameter {
                        field: format!("links[{i}].{what}"),
                        value,
                        allowed: "> 1e-15 on mujoco (MuJoCo's floor for moving bodies)",
                    });
                }
            }
        }
        self.capabilities().check_model(model)
    }

    fn with_setting(&self, key: &str, value: &str) -> Result<Box<dyn Backend>, BackendError> {
        match (key, value.parse::<Integrator>()) {
            ("integrator", Ok(integrator)) => Ok(Box::new(Mujoco { integrator })),
            _ => Err(BackendError::Unknown {
                kind: "setting of mujoco".into(),
                name: format!("{key}={value}"),
                known: format!("integrator = {}", Integrator::names()),
            }),
        }
    }
}

/// One spanning muscle's path as MuJoCo's tendon computes it at a posture.
#[derive(Debug, Clone, PartialEq)]
pub struct TendonGeometry {
    /// The muscle's length `s x` (m): MuJoCo's tendon length plus the
    /// path's constant `s · shift` (docs/backends.md).
    pub length: f64,
    /// `∂(s x)/∂θ_j` at every joint (m): MuJoCo's tendon Jacobian.
    pub moment_arms: Vec<f64>,
}

/// MuJoCo's own geometry of `model`'s spanning muscles (its fixed and
/// spatial tendons, in [`LimbModel::spanning`]'s order) at joint angles
/// `theta`, to set beside trilimb's paths.
pub fn tendon_geometry(
    model: &LimbModel,
    theta: &[f64],
) -> Result<Vec<TendonGeometry>, BackendError> {
    Mujoco::default().capabilities().check_model(model)?;
    let mut sim = Sim::new(model, 1e-3, Integrator::Rk4)?;
    sim.set_state(theta, &vec![0.0; theta.len()]);
    // SAFETY: model and data belong together; the position stage computes
    // the tendons, read before anything else runs on this data.
    unsafe { mujoco_rs::mujoco_c::mj_fwdPosition(sim.m(), sim.data) };
    let (m, d) = unsafe { (&*sim.m(), &*sim.data) };
    let tendons = unsafe { callback::tendons_of(m, d) };
    Ok(model
        .spanning()
        .iter()
        .enumerate()
        .map(|(t, &k)| {
            let scale = model.muscles()[k].path.scale();
            let mut moment_arms = vec![0.0; model.n()];
            let start = tendons.adr[t] as usize;
            for e in start..start + tendons.nnz[t] as usize {
                moment_arms[tendons.col[e] as usize] = tendons.jac[e];
            }
            TendonGeometry {
                length: scale * xml::tendon_shift(model, k) + tendons.length[t],
                moment_arms,
            }
        })
        .collect())
}

/// A compiled model and its data, stepped through MuJoCo's C API: the data
/// is made from, and always used with, the model it owns.
struct Sim {
    model: MjModel,
    data: *mut mjData,
}

impl Sim {
    /// The limb's model: one hinge per joint, so `nq = nv = n`, which every
    /// state access (and the passive callback) relies on; checked here.
    fn new(model: &LimbModel, dt: f64, integrator: Integrator) -> Result<Self, BackendError> {
        let sim = Self::from_mjcf(&xml::mjcf(model, dt, integrator))?;
        // SAFETY: the model is valid while `sim` lives.
        let m = unsafe { &*sim.m() };
        if m.nq as usize != model.n() || m.nv as usize != model.n() {
            return Err(BackendError::Engine {
                engine: "mujoco",
                problem: format!(
                    "its model has nq = {}, nv = {} for a limb of {} hinge joints",
                    m.nq,
                    m.nv,
                    model.n()
                ),
            });
        }
        Ok(sim)
    }

    /// The model of an MJCF text, and its data.
    fn from_mjcf(text: &str) -> Result<Self, BackendError> {
        callback::install();
        let model = MjModel::from_xml_string(text).map_err(|e| {
            let e = e.to_string();
            let e = e.split_whitespace().collect::<Vec<_>>().join(" ");
            BackendError::Engine {
                engine: "mujoco",
                problem: e,
            }
        })?;
        // SAFETY: the model is valid; the data is deleted in `drop`.
        let data = unsafe { mj_makeData(model.ffi()) };
        if data.is_null() {
            return Err(BackendError::Engine {
                engine: "mujoco",
                problem: "it could not allocate the model's data".into(),
            });
        }
        Ok(Self { model, data })
    }

    fn m(&self) -> *const mjModel {
        self.model.ffi()
    }

    /// The joint angles and rates into `theta`, `omega`.
    fn joints(&self, theta: &mut [f64], omega: &mut [f64]) {
        // SAFETY: qpos and qvel hold nq = nv = n values.
        let d = unsafe { &*self.data };
        for i in 0..theta.len() {
            theta[i] = PI + unsafe { *d.qpos.add(i) };
            omega[i] = unsafe { *d.qvel.add(i) };
        }
    }

    fn set_state(&mut self, theta: &[f64], omega: &[f64]) {
        // SAFETY: as in `joints`.
        let d = unsafe { &mut *self.data };
        for i in 0..theta.len() {
            unsafe {
                *d.qpos.add(i) = theta[i] - PI;
                *d.qvel.add(i) = omega[i];
            }
        }
    }

    fn set_timestep(&mut self, h: f64) {
        // SAFETY: only the option struct changes, between steps; nothing
        // else holds a reference into the model.
        unsafe { self.model.ffi_mut().opt.timestep = h };
    }

    /// How many times MuJoCo found a diverging state (and reset it).
    /// The variable MuJoCo's last divergence warning names: `lastinfo` of
    /// a bad position, rate or acceleration is its dof (a bad acceleration
    /// makes the next rate bad).
    fn diverged_dof(&self) -> StateVariable {
        // SAFETY: the data is valid.
        let w = unsafe { &(*self.data).warning };
        let dof = |k: mjtWarning| w[k as usize].lastinfo.max(0) as usize;
        if w[mjtWarning::mjWARN_BADQPOS as usize].number > 0 {
            StateVariable::Angle(dof(mjtWarning::mjWARN_BADQPOS))
        } else if w[mjtWarning::mjWARN_BADQVEL as usize].number > 0 {
            StateVariable::Rate(dof(mjtWarning::mjWARN_BADQVEL))
        } else {
            StateVariable::Rate(dof(mjtWarning::mjWARN_BADQACC))
        }
    }

    fn divergences(&self) -> i32 {
        // SAFETY: the data is valid.
        let w = unsafe { &(*self.data).warning };
        [
            mjtWarning::mjWARN_BADQPOS,
            mjtWarning::mjWARN_BADQVEL,
            mjtWarning::mjWARN_BADQACC,
        ]
        .iter()
        .map(|k| w[*k as usize].number)
        .sum()
    }

    fn step(&mut self) {
        // SAFETY: model and data belong together.
        unsafe { mj_step(self.m(), self.data) }
    }

    fn set_time(&mut self, t: f64) {
        // SAFETY: the data is valid.
        unsafe { (*self.data).time = t }
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        // SAFETY: made by mj_makeData, deleted once.
        unsafe { mj_deleteData(self.data) }
    }
}

fn simulate(
    model: &LimbModel,
    run: &Run,
    integrator: Integrator,
) -> Result<Trajectory, BackendError> {
    let start = Instant::now();
    let n = model.n();
    let dt = crate::run::fixed_dt(run);
    let mut sim = Sim::new(model, dt, integrator)?;
    let equations = ReducedEquations::new(model);
    let mut rec = Recorder::new(n, false, run);
    let mut obs = Observation::new(n, false);
    let mut y = vec![0.0; 2 * n];
    let mut joint = vec![0.0; 2 * n];
    let mut theta = vec![0.0; n];
    let mut omega = vec![0.0; n];
    let mut sample = |rec: &mut Recorder, t: f64, theta: &[f64], omega: &[f64], last: bool| {
        y[..n].copy_from_slice(theta);
        y[n..].copy_from_slice(omega);
        crate::integrate::Observe::observe(&equations, &y, &mut obs);
        rec.record(t, &obs, last);
    };
    let mut status = RunStatus::Finished;
    let mut steps: u64 = 0;
    let mut t = 0.0;
    sim.set_state(&run.initial.theta, &run.initial.omega);
    sample(&mut rec, 0.0, &run.initial.theta, &run.initial.omega, false);
    // The last state found inside every joint's range: (t, θ, ω).
    let mut inside = (0.0, run.initial.theta.clone(), run.initial.omega.clone());
    let mut next_sample = 1u64;
    let end = run.duration;
    let forces = Forces::new(model);
    // The at-rest hold: the samples' joint angles.
    let mut rest = RestWatch::of(run, n);
    let mut at_rest = None;
    'segments: for seg in run.activation.segments() {
        if seg.t0 >= end {
            break;
        }
        let t1 = seg.t1.min(end);
        if let Some(w) = rest.as_mut() {
            w.begin_piece(&seg, end);
        }
        // The callback's torques, for this piece of the schedule.
        let scope = Scope::enter(&forces, &seg);
        while t < t1 - 1e-12 * t1.max(1.0) {
            let sample_t = (next_sample as f64 * run.sample_interval).min(end);
            let target = sample_t.min(t1);
            let (h, t_next) = crate::run::fixed_step(t, target, dt);
            sim.joints(&mut theta, &mut omega);
            if let (Some(stop), true) = (run.stop.as_deref(), steps > 0) {
                joint[..n].copy_from_slice(&theta);
                joint[n..].copy_from_slice(&omega);
                if let Some(region) = stop.region_containing(&joint) {
                    status = RunStatus::Settled { t, region };
                    break 'segments;
                }
            }
            inside = (t, theta.clone(), omega.clone());
            sim.set_timestep(h);
            sim.set_time(t);
            let diverged = sim.divergences();
            scope.clear();
            sim.step();
            steps += 1;
            sim.joints(&mut theta, &mut omega);
            if scope.panicked() {
                return Err(BackendError::Worker {
                    engine: "mujoco",
                    problem: "its passive-force callback panicked (a bug: please report it); the run was stopped".into(),
                });
            }
            // Before the range check: a state that is not finite is out of
            // every range. MuJoCo resets a state whose acceleration, rate or position is
            // bad, and counts a warning whose `lastinfo` is the dof.
            let variable = StateVariable::first_non_finite(&theta, &omega)
                .or_else(|| (sim.divergences() > diverged).then(|| sim.diverged_dof()));
            if let Some(variable) = variable {
                status = RunStatus::NonFinite { t, variable };
                break 'segments;
            }
            let out_of_range = scope
                .out_of_range()
                .or_else(|| model.first_joint_out_of_range(&theta));
            if let Some(j) = out_of_range {
                // Put the crossing where the joint angle, linear over the
                // step, meets the limit (the step's start if a stage
                // crossed it and the end came back).
                let (lo, hi) = model.joint_range(j);
                let (before, now) = (inside.1[j], theta[j]);
                let limit = if now <= lo { lo } else { hi };
                let f = if (lo..=hi).contains(&now) {
                    0.0
                } else {
                    ((before - limit) / (before - now)).clamp(0.0, 1.0)
                };
                status = RunStatus::JointLimit {
                    t: t + f * (t_next - t),
                    joint: j,
                };
                break 'segments;
            }
            t = t_next;
            if t == sample_t {
                sample(&mut rec, t, &theta, &omega, t >= end);
                next_sample += 1;
                if let Some(w) = rest.as_mut()
                    && w.at_rest(t, &theta)
                {
                    // Hold this state to the end: the remaining samples
                    // repeat it.
                    at_rest = Some(t);
                    for held in held_samples(run, next_sample, t) {
                        sample(&mut rec, held, &theta, &omega, held >= end);
                    }
                    t = end;
                    break 'segments;
                }
            }
        }
    }
    let (theta, omega) = match status {
        RunStatus::Finished => (theta, omega),
        RunStatus::JointLimit { .. }
        | RunStatus::StepSizeUnderflow { .. }
        | RunStatus::NonFinite { .. } => {
            let (t_in, th, om) = inside;
            if rec.last_time().is_some_and(|l| l < t_in) {
                sample(&mut rec, t_in, &th, &om, true);
            }
            (th, om)
        }
        _ => {
            if rec.last_time().is_some_and(|l| l < t) {
                sample(&mut rec, t, &theta, &omega, true);
            }
            (theta, omega)
        }
    };
    let mut traj = rec.finish();
    traj.diagnostics.at_rest = at_rest;
    traj.final_state = LimbState {
        theta,
        omega,
        muscle_state: Vec::new(),
    };
    traj.status = status;
    let stages = if integrator == Integrator::Rk4 { 4 } else { 1 };
    traj.cost = Cost {
        rhs_evals: stages * steps,
        steps,
        rejected: 0,
        jacobians: 0,
        wall_s: start.elapsed().as_secs_f64(),
    };
    Ok(traj)
}
