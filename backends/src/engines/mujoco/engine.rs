//! The MuJoCo engine itself (built with the cargo feature `mujoco`).

mod actuator;
mod callback;
mod plugin;
mod xml;

pub use actuator::{ActuatorJoint, MuscleGeometry};
pub use plugin::{PLUGIN, register_plugin};
pub use xml::Integrator;

use crate::engines::{Capabilities, Joints, Setting, Stepping};
use crate::fixed_step::{FixedStepEngine, Stop, crossing};
use crate::path::PathKind;
use crate::record::Observation;
use crate::schedule::Segment;
use crate::{
    Backend, BackendError, ExportFormat, LimbModel, LimbState, ReducedEquations, Run,
    StateVariable, Trajectory,
};
use callback::{Forces, Scope};
use mujoco_rs::mujoco_c::{mj_deleteData, mj_makeData, mj_step, mjData, mjModel, mjtWarning};
use mujoco_rs::wrappers::MjModel;
use std::f64::consts::PI;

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
            // Stepped by explicit Euler beside MuJoCo's state, as the
            // rapier engines step them (`callback.rs`).
            muscle_state: true,
            joints: Joints::Exact,
            joint_springs: false,
            settings: &SETTINGS,
            static_optimization: false,
            // A pair's torque comes from trilimb's pair, every spanning
            // muscle's from MuJoCo's own tendon (fixed or spatial), read in
            // the passive callback.
            paths: &PathKind::ALL,
            exports: &[ExportFormat::Mjcf],
        }
    }

    fn export(
        &self,
        scenario: &crate::scenario::Scenario,
        activation: &[f64],
        format: ExportFormat,
    ) -> Result<String, BackendError> {
        let model = scenario.model();
        crate::export::check(&self.capabilities(), format, model)?;
        // The step the engine takes on the scenario's runs (its `dt`,
        // shortened to land on the samples).
        let run = scenario.run(&scenario.conditions()[0].name)?;
        let xml = xml::mjcf(model, crate::fixed_step::fixed_dt(&run), self.integrator);
        Ok(plugin::with_plugin(&xml, scenario, activation))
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
        let (q, qd) = self.coordinates();
        for i in 0..theta.len() {
            theta[i] = PI + q[i];
            omega[i] = qd[i];
        }
    }

    /// MuJoCo's joint coordinates `q = θ − π` and their rates.
    fn coordinates(&self) -> (&[f64], &[f64]) {
        // SAFETY: the data is made from, and used with, this model, whose
        // chain has nq = nv = n (checked in `new`); the slices live as
        // long as `self`.
        unsafe { callback::coordinates(&*self.m(), &*self.data) }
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
    let mut sim = Sim::new(model, crate::fixed_step::fixed_dt(run), integrator)?;
    sim.set_state(&run.initial.theta, &run.initial.omega);
    let forces = Forces::new(model);
    let n = model.n();
    let states = forces.initial_state(run);
    let mut stepper = Stepper {
        model,
        sim,
        equations: ReducedEquations::new(model),
        forces: &forces,
        scope: None,
        inside: (run.initial.theta.iter())
            .chain(&run.initial.omega)
            .chain(&states)
            .copied()
            .collect(),
        ended: false,
        y: vec![0.0; 2 * n + states.len()],
        states,
        stages: if integrator == Integrator::Rk4 { 4 } else { 1 },
    };
    crate::fixed_step::drive(model, run, &mut stepper, false)
}

/// MuJoCo's data as the fixed-step driver steps it: the torques come from
/// the passive callback at every stage, under the piece of the schedule
/// its [`Scope`] holds, at the muscles' states stepped by explicit Euler
/// from the step's start ([`Forces::begin_step`]).
struct Stepper<'a> {
    model: &'a LimbModel,
    sim: Sim,
    equations: ReducedEquations<'a>,
    forces: &'a Forces<'a>,
    scope: Option<Scope<'a>>,
    /// The last state found inside every range, `(θ, ω, s)`.
    inside: Vec<f64>,
    /// Whether the run ends on `inside`.
    ended: bool,
    /// `(θ, ω, s)` of the current state.
    y: Vec<f64>,
    /// The muscles' internal states `s`, as stepped so far.
    states: Vec<f64>,
    stages: u64,
}

impl Stepper<'_> {
    /// `(θ, ω, s)` of the state the run is on into `y`.
    fn current(&mut self) {
        let n = self.model.n();
        if self.ended {
            self.y.copy_from_slice(&self.inside);
        } else {
            let (theta, rest) = self.y.split_at_mut(n);
            let (omega, s) = rest.split_at_mut(n);
            self.sim.joints(theta, omega);
            s.copy_from_slice(&self.states);
        }
    }
}

impl FixedStepEngine for Stepper<'_> {
    fn muscle_state(&self) -> &[f64] {
        &self.states
    }

    fn begin_piece(&mut self, seg: &Segment) {
        // The previous piece's scope ends before this one begins.
        self.scope = None;
        self.scope = Some(Scope::enter(self.forces, seg.clone()));
    }

    fn read(&mut self, x: &mut [f64]) -> Result<(), StateVariable> {
        // Checked after every step.
        let n = self.model.n();
        let (theta, rest) = x.split_at_mut(n);
        let (omega, s) = rest.split_at_mut(n);
        self.sim.joints(theta, omega);
        s.copy_from_slice(&self.states);
        Ok(())
    }

    /// The muscles' state rates at the step's start, from which every
    /// stage's forces take the states at its own time
    /// ([`Forces::begin_step`]); rates that are not finite stop the run
    /// before MuJoCo steps.
    fn prepare(
        &mut self,
        t: f64,
        _h: f64,
        seg: &Segment,
        _x: &[f64],
        _inside: &[f64],
    ) -> Result<Option<Stop>, BackendError> {
        if self.states.is_empty() {
            return Ok(None);
        }
        // At MuJoCo's own coordinates, as its first stage (and the
        // plugin) sees them.
        let (q, qd) = self.sim.coordinates();
        Ok(self
            .forces
            .begin_step(seg, t, q, qd, &self.states)
            .err()
            .map(|i| Stop::NonFinite(StateVariable::MuscleState(i))))
    }

    fn mark_inside(&mut self, x: &[f64]) {
        self.inside.copy_from_slice(x);
    }

    /// MuJoCo's step; a state that is not finite (checked before the range:
    /// it is out of every range), then MuJoCo's own divergence warnings
    /// (after which it resets the state; `lastinfo` names the dof), then a
    /// joint or muscle a stage found out of range stop the run.
    fn step(&mut self, t: f64, h: f64, before: &[f64]) -> Result<Option<Stop>, BackendError> {
        let Some(scope) = self.scope.as_ref() else {
            return Err(BackendError::Engine {
                engine: "mujoco",
                problem: "a step outside a piece of the schedule".into(),
            });
        };
        self.sim.set_timestep(h);
        self.sim.set_time(t);
        let diverged = self.sim.divergences();
        scope.clear();
        self.sim.step();
        self.forces.end_step(h, &mut self.states);
        if scope.panicked() {
            return Err(BackendError::Worker {
                engine: "mujoco",
                problem: "its passive-force callback panicked (a bug: please report it); the run was stopped".into(),
            });
        }
        let (theta, omega) = self.y.split_at_mut(self.model.n());
        self.sim.joints(theta, omega);
        let (theta, omega) = (&*theta, &*omega);
        let variable = StateVariable::first_non_finite(theta, omega)
            .or_else(|| (self.sim.divergences() > diverged).then(|| self.sim.diverged_dof()));
        if let Some(variable) = variable {
            return Ok(Some(Stop::NonFinite(variable)));
        }
        let out_of_range = scope
            .out_of_range()
            .or_else(|| self.model.first_joint_out_of_range(theta));
        Ok(out_of_range.map(|joint| Stop::JointLimit {
            joint,
            fraction: crossing(self.model, joint, before[joint], theta[joint]),
        }))
    }

    fn end_on(&mut self, inside: bool) {
        self.ended = inside;
        if inside {
            self.states
                .copy_from_slice(&self.inside[2 * self.model.n()..]);
        }
        self.scope = None;
    }

    fn observe(&mut self, obs: &mut Observation) -> Result<(), StateVariable> {
        self.current();
        crate::integrate::Observe::observe(&self.equations, &self.y, obs);
        Ok(())
    }

    fn final_state(&mut self) -> LimbState {
        self.current();
        let n = self.model.n();
        LimbState {
            theta: self.y[..n].to_vec(),
            omega: self.y[n..2 * n].to_vec(),
            muscle_state: self.y[2 * n..].to_vec(),
        }
    }

    fn evaluations_per_step(&self) -> u64 {
        self.stages
    }
}
