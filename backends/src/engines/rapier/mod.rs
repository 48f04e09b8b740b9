//! `rapier-multibody` and `rapier-impulse`: the limb in rapier2d, as a
//! reduced-coordinate multibody (revolute multibody joints) and as free
//! bodies held by impulse joints (docs/model.md §4c).
//!
//! Masses and inertias are exact (`additional_mass_properties`, no
//! colliders, so no contacts). Muscle torques are computed from the joint
//! state at the start of every step and applied as couples; gravity and the
//! model's `kf`, `kτ` damping likewise. Everything in rapier that would change
//! the physics is off: multibody joint damping (0.1 by default), sleeping,
//! CCD, the per-step rotation clamp of impulse bodies, and the linear
//! velocity cap. The step is `SolverSettings::dt`, shortened so that samples
//! and schedule breakpoints fall on step ends; `SolverSettings::substeps` is
//! rapier's `num_solver_iterations`.
//!
//! The engine is `rapier2d-f64`; the `rapier-f32` feature switches to
//! `rapier2d` (f32) for comparison.

// `as Real` is the identity with rapier2d-f64 and a conversion with the
// `rapier-f32` feature: the casts are needed for one of the two builds.
#![allow(clippy::unnecessary_cast)]

#[cfg(feature = "rapier-f32")]
use rapier2d as rapier;
#[cfg(not(feature = "rapier-f32"))]
use rapier2d_f64 as rapier;

use super::{Capabilities, Joints, Registration, Stepping};
use crate::dynamics::MuscleDrive;
use crate::model::{BASE_ORIENTATION, wrap_joint_angle};
use crate::path::PathKind;
use crate::record::{Observation, Recorder, RestWatch, held_samples};
use crate::{
    Backend, BackendError, Cost, LimbModel, LimbState, NewtonEuler, Run, RunStatus, StateVariable,
    Trajectory,
};
use rapier::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

/// The crate and precision the rapier backends run on.
pub const RAPIER_ENGINE: &str = if cfg!(feature = "rapier-f32") {
    "rapier2d 0.36 (f32)"
} else {
    "rapier2d-f64 0.36 (f64)"
};

/// rapier2d's reduced-coordinate multibody (`rapier-multibody`).
#[derive(Debug, Clone, Copy, Default)]
pub struct RapierMultibody;

/// rapier2d's impulse joints between free bodies (`rapier-impulse`).
#[derive(Debug, Clone, Copy, Default)]
pub struct RapierImpulse;

/// The crates the rapier engines compute with (the f64 engine; `rapier2d`
/// with the `rapier-f32` feature).
const RAPIER_CRATES: &[&str] = &["rapier2d-f64", "rapier2d"];

/// `rapier-multibody`'s entry in the registry.
pub(crate) const MULTIBODY: Registration = Registration {
    name: "rapier-multibody",
    build: || Ok(Box::new(RapierMultibody)),
    crates: RAPIER_CRATES,
    found: None,
};

/// `rapier-impulse`'s entry in the registry.
pub(crate) const IMPULSE: Registration = Registration {
    name: "rapier-impulse",
    build: || Ok(Box::new(RapierImpulse)),
    crates: RAPIER_CRATES,
    found: None,
};

/// The rapier engines: fixed-step, first-order, muscle states stepped with
/// the bodies; the multibody's joints are exact (reduced coordinates), the
/// impulse joints open by a gap.
const fn capabilities(joints: Joints) -> Capabilities {
    Capabilities {
        stepping: Stepping::FixedStep,
        muscle_state: true,
        joints,
        settings: &[],
        static_optimization: false,
        paths: &PathKind::ALL,
    }
}

impl Backend for RapierMultibody {
    fn name(&self) -> &'static str {
        MULTIBODY.name
    }
    fn capabilities(&self) -> Capabilities {
        capabilities(Joints::Exact)
    }
    fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError> {
        simulate(model, run, JointKind::Multibody)
    }
    fn check(&self, model: &LimbModel, run: &Run) -> Result<(), BackendError> {
        run.validate_fixed_step(model)
    }
}

impl Backend for RapierImpulse {
    fn name(&self) -> &'static str {
        IMPULSE.name
    }
    fn capabilities(&self) -> Capabilities {
        capabilities(Joints::Gaps)
    }
    fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError> {
        simulate(model, run, JointKind::Impulse)
    }
    fn check(&self, model: &LimbModel, run: &Run) -> Result<(), BackendError> {
        run.validate_fixed_step(model)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum JointKind {
    Multibody,
    Impulse,
}

fn v(x: f64, y: f64) -> Vector {
    Vector::new(x as Real, y as Real)
}

/// The limb in a rapier world.
struct Chain {
    world: PhysicsWorld,
    links: Vec<RigidBodyHandle>,
}

fn build(
    model: &LimbModel,
    initial: &LimbState,
    joints: JointKind,
    run: &Run,
) -> Result<Chain, BackendError> {
    let n = model.n();
    let mut world = PhysicsWorld::new();
    let [gx, gy] = model.gravity();
    world.gravity = v(gx, gy);
    let ip = &mut world.integration_parameters;
    ip.dt = run.solver.dt as Real;
    ip.num_solver_iterations = run.solver.substeps;
    // No velocity cap (it is normalised by the length unit, 1 m here).
    ip.normalized_max_linear_velocity = Real::MAX;
    let ground = world.insert_body(RigidBodyBuilder::fixed());
    let bodies = NewtonEuler::bodies_from_joints(model, &initial.theta, &initial.omega);
    let mut links = Vec::with_capacity(n);
    for (link, b) in model.links().iter().zip(&bodies) {
        let rb = RigidBodyBuilder::dynamic()
            .translation(v(b.centre[0], b.centre[1]))
            .rotation(b.orientation as Real)
            .linvel(v(b.velocity[0], b.velocity[1]))
            .angvel(b.angular_velocity as Real)
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                link.mass as Real,
                link.inertia as Real,
            ))
            .linear_damping(0.0)
            .angular_damping(0.0)
            .can_sleep(false)
            .ccd_enabled(false)
            .allow_fast_rotation(true);
        links.push(world.insert_body(rb));
    }
    let b = model.base_offset();
    let mut handle = None;
    for i in 0..n {
        let (parent, anchor1) = if i == 0 {
            (ground, v(0.0, 0.0))
        } else {
            (links[i - 1], v(model.links()[i - 1].distal(), 0.0))
        };
        let anchor2 = if i == 0 {
            v(b, 0.0)
        } else {
            v(-model.links()[i].com, 0.0)
        };
        let joint = RevoluteJointBuilder::new()
            .local_anchor1(anchor1)
            .local_anchor2(anchor2)
            .contacts_enabled(false);
        match joints {
            JointKind::Multibody => {
                handle = world.insert_multibody_joint(parent, links[i], joint);
                if handle.is_none() {
                    return Err(BackendError::Engine {
                        engine: "rapier",
                        problem: format!("it refused the multibody joint of link {}", i + 1),
                    });
                }
            }
            JointKind::Impulse => {
                world.insert_impulse_joint(parent, links[i], joint);
            }
        }
    }
    if let (JointKind::Multibody, Some(h)) = (joints, handle) {
        let bodies = &mut world.bodies;
        let (mb, _) = world
            .multibody_joints
            .get_mut(h)
            .ok_or_else(|| BackendError::Engine {
                engine: "rapier",
                problem: "the multibody vanished".into(),
            })?;
        mb.forward_kinematics(bodies, true);
        // Joint coordinates: relative rotations, q_1 = ψ_1 (the ground frame
        // is unrotated), q_i = ψ_i − ψ_{i−1} = θ_i − π; rates q̇_i = θ̇_i.
        let q: Vec<Real> = initial
            .theta
            .iter()
            .enumerate()
            .map(|(i, t)| (t - PI + if i == 0 { BASE_ORIENTATION } else { 0.0 }) as Real)
            .collect();
        if mb.ndofs() != n {
            return Err(BackendError::Engine {
                engine: "rapier",
                problem: format!(
                    "its multibody has {} degrees of freedom, the limb {n}",
                    mb.ndofs()
                ),
            });
        }
        mb.apply_displacements(&q);
        for (i, w) in initial.omega.iter().enumerate() {
            mb.generalized_velocity_mut()[i] = *w as Real;
        }
        mb.damping_mut().fill(0.0);
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
    }
    // Mass properties apply at the first step: take one of zero length.
    let dt = world.integration_parameters.dt;
    world.integration_parameters.dt = 0.0;
    world.step();
    world.integration_parameters.dt = dt;
    Ok(Chain { world, links })
}

/// Body state read back in the terms of docs/model.md §4.
#[derive(Clone)]
struct Snapshot {
    psi: Vec<f64>,
    w: Vec<f64>,
    c: Vec<[f64; 2]>,
    vel: Vec<[f64; 2]>,
}

impl Chain {
    fn snapshot(&self) -> Snapshot {
        let n = self.links.len();
        let mut s = Snapshot {
            psi: vec![0.0; n],
            w: vec![0.0; n],
            c: vec![[0.0; 2]; n],
            vel: vec![[0.0; 2]; n],
        };
        self.read(&mut s);
        s
    }

    /// The bodies' state into `s`, without allocating.
    fn read(&self, s: &mut Snapshot) {
        for (i, h) in self.links.iter().enumerate() {
            let rb = &self.world.bodies[*h];
            s.psi[i] = rb.rotation().angle() as f64;
            s.w[i] = rb.angvel() as f64;
            let t = rb.translation();
            s.c[i] = [t.x as f64, t.y as f64];
            let l = rb.linvel();
            s.vel[i] = [l.x as f64, l.y as f64];
        }
    }
}

impl Snapshot {
    /// `o`'s values into `self` (the same limb), without allocating.
    fn copy_from(&mut self, o: &Snapshot) {
        self.psi.copy_from_slice(&o.psi);
        self.w.copy_from_slice(&o.w);
        self.c.copy_from_slice(&o.c);
        self.vel.copy_from_slice(&o.vel);
    }

    fn joints(&self, theta: &mut [f64], omega: &mut [f64]) {
        let (mut pp, mut pw) = (BASE_ORIENTATION, 0.0);
        for i in 0..self.psi.len() {
            theta[i] = wrap_joint_angle(PI + self.psi[i] - pp);
            omega[i] = self.w[i] - pw;
            pp = self.psi[i];
            pw = self.w[i];
        }
    }
    /// The first variable of the bodies' state that is not finite: a
    /// link's orientation (as its joint's angle), its rate, then its
    /// position and velocity.
    fn first_non_finite(&self) -> Option<StateVariable> {
        let bad = |p: &[f64; 2]| !(p[0].is_finite() && p[1].is_finite());
        self.psi
            .iter()
            .position(|x| !x.is_finite())
            .map(StateVariable::Angle)
            .or_else(|| {
                self.w
                    .iter()
                    .position(|x| !x.is_finite())
                    .map(StateVariable::Rate)
            })
            .or_else(|| self.c.iter().position(bad).map(StateVariable::LinkPosition))
            .or_else(|| {
                self.vel
                    .iter()
                    .position(bad)
                    .map(StateVariable::LinkVelocity)
            })
    }
}

fn simulate(model: &LimbModel, run: &Run, joints: JointKind) -> Result<Trajectory, BackendError> {
    run.validate_fixed_step(model)?;
    let start = Instant::now();
    let n = model.n();
    let drive = MuscleDrive::new(model);
    let mut states = drive.initial_state(run);
    let mut chain = build(model, &run.initial, joints, run)?;
    let dt = crate::run::fixed_dt(run);
    let has_gaps = joints == JointKind::Impulse;
    let mut rec = Recorder::new(n, has_gaps, run);
    let mut obs = Observation::new(n, has_gaps);
    let mut theta = vec![0.0; n];
    let mut omega = vec![0.0; n];
    let mut tau = vec![0.0; n + 1];
    let mut act = vec![0.0; model.n_muscles()];
    let mut rate = vec![0.0; states.len()];
    let mut joint = vec![0.0; 2 * n + states.len()];
    let mut status = RunStatus::Finished;
    let mut steps: u64 = 0;
    let mut t = 0.0;
    // The bodies before and after a step, read into the same buffers.
    let mut snap = chain.snapshot();
    let mut after = snap.clone();
    // The last state found inside every joint's range: (t, θ, bodies, muscles).
    let mut inside = (0.0, run.initial.theta.clone(), snap.clone(), states.clone());
    observe(model, &drive, &snap, &states, &mut obs);
    rec.record(0.0, &obs, false);
    let mut next_sample = 1u64;
    let end = run.duration;
    // The at-rest hold: the samples' joint angles and muscle states.
    let mut rest = RestWatch::of(run, n + states.len());
    let mut at_rest = None;
    'segments: for seg in run.activation.segments() {
        if seg.t0 >= end {
            break;
        }
        let t1 = seg.t1.min(end);
        if let Some(w) = rest.as_mut() {
            w.begin_piece(&seg, end);
        }
        while t < t1 - 1e-12 * t1.max(1.0) {
            let sample_t = (next_sample as f64 * run.sample_interval).min(end);
            let target = sample_t.min(t1);
            let (h, t_after) = crate::run::fixed_step(t, target, dt);
            chain.read(&mut snap);
            if let Some(variable) = snap.first_non_finite() {
                status = RunStatus::NonFinite { t, variable };
                break 'segments;
            }
            snap.joints(&mut theta, &mut omega);
            if let (Some(stop), true) = (run.stop.as_deref(), steps > 0) {
                joint[..n].copy_from_slice(&theta);
                joint[n..2 * n].copy_from_slice(&omega);
                joint[2 * n..].copy_from_slice(&states);
                if let Some(region) = stop.region_containing(&joint) {
                    status = RunStatus::Settled { t, region };
                    break 'segments;
                }
            }
            seg.at(t, &mut act);
            if let Err(j) = drive.torques(&theta, &omega, &act, &states, &mut tau[..n], &mut rate) {
                // The limit was crossed in the last step: end on the last
                // state inside the range, and put the crossing where the
                // joint angle, linear over the step, meets the limit.
                let (lo, hi) = model.joint_range(j);
                let (before, now) = (inside.1[j], theta[j]);
                let limit = if now <= lo { lo } else { hi };
                // A joint inside its range: a spanning muscle left its
                // length range, put at the last state inside (as MuJoCo).
                let f = if now > lo && now < hi {
                    0.0
                } else {
                    ((before - limit) / (before - now)).clamp(0.0, 1.0)
                };
                status = RunStatus::JointLimit {
                    t: inside.0 + f * (t - inside.0),
                    joint: j,
                };
                break 'segments;
            }
            // Torques (or muscle-state rates) that are not finite: the run
            // diverges here. rapier's impulse solver would not say so (it
            // leaves such a body where it is), so it is checked before
            // they are applied.
            if let Some(variable) = tau[..n]
                .iter()
                .position(|x| !x.is_finite())
                .map(StateVariable::Rate)
                .or_else(|| {
                    rate.iter()
                        .position(|x| !x.is_finite())
                        .map(StateVariable::MuscleState)
                })
            {
                status = RunStatus::NonFinite { t, variable };
                break 'segments;
            }
            for (s, r) in states.iter_mut().zip(&rate) {
                *s += h * r;
            }
            tau[n] = 0.0;
            for i in 0..n {
                let rb = &mut chain.world.bodies[chain.links[i]];
                rb.reset_torques(false);
                rb.reset_forces(false);
                let couple = tau[i] - tau[i + 1] - model.ktau() * snap.w[i];
                rb.add_torque(couple as Real, false);
                if model.kf() != 0.0 {
                    let f = [-model.kf() * snap.vel[i][0], -model.kf() * snap.vel[i][1]];
                    rb.add_force(v(f[0], f[1]), false);
                }
            }
            inside.0 = t;
            inside.1.copy_from_slice(&theta);
            inside.2.copy_from(&snap);
            inside.3.copy_from_slice(&states);
            chain.world.integration_parameters.dt = h as Real;
            chain.world.step();
            steps += 1;
            t = t_after;
            if t == sample_t {
                chain.read(&mut after);
                if let Some(variable) = after.first_non_finite() {
                    status = RunStatus::NonFinite { t, variable };
                    break 'segments;
                }
                observe(model, &drive, &after, &states, &mut obs);
                rec.record(t, &obs, t >= end);
                next_sample += 1;
                if let Some(w) = rest.as_mut() {
                    joint[..n].copy_from_slice(&obs.theta);
                    joint[n..n + states.len()].copy_from_slice(&states);
                    if w.at_rest(t, &joint[..n + states.len()]) {
                        // Hold this state to the end: the remaining samples
                        // repeat it.
                        at_rest = Some(t);
                        for held in held_samples(run, next_sample, t) {
                            rec.record(held, &obs, held >= end);
                        }
                        t = end;
                        break 'segments;
                    }
                }
            }
        }
    }
    let (snap, states) = match status {
        RunStatus::JointLimit { .. } => {
            let (t_in, _, snap, states) = inside;
            if rec.last_time().is_some_and(|l| l < t_in) {
                observe(model, &drive, &snap, &states, &mut obs);
                rec.record(t_in, &obs, true);
            }
            (snap, states)
        }
        _ => {
            let snap = chain.snapshot();
            if !status.is_finished()
                && rec.last_time().is_some_and(|l| l < t)
                && snap.first_non_finite().is_none()
            {
                observe(model, &drive, &snap, &states, &mut obs);
                rec.record(t, &obs, true);
            }
            (snap, states)
        }
    };
    let mut traj = rec.finish();
    traj.diagnostics.at_rest = at_rest;
    snap.joints(&mut theta, &mut omega);
    traj.final_state = LimbState {
        theta: theta.clone(),
        omega: omega.clone(),
        muscle_state: states,
    };
    traj.status = status;
    traj.cost = Cost {
        rhs_evals: steps,
        steps,
        rejected: 0,
        jacobians: 0,
        wall_s: start.elapsed().as_secs_f64(),
    };
    Ok(traj)
}

/// What a sample shows of a snapshot.
fn observe(
    model: &LimbModel,
    drive: &MuscleDrive,
    s: &Snapshot,
    states: &[f64],
    o: &mut Observation,
) {
    s.joints(&mut o.theta, &mut o.omega);
    let [gx, gy] = model.gravity();
    let mut energy = drive.passive_energy(&o.theta, states);
    let b = model.base_offset();
    for (i, link) in model.links().iter().enumerate() {
        let e = [s.psi[i].cos(), s.psi[i].sin()];
        let distal = link.distal();
        o.tips[i] = [s.c[i][0] + distal * e[0], s.c[i][1] + distal * e[1]];
        if !o.gaps.is_empty() {
            let r = if i == 0 { b } else { -link.com };
            let p = [s.c[i][0] + r * e[0], s.c[i][1] + r * e[1]];
            let q = if i == 0 { [0.0, 0.0] } else { o.tips[i - 1] };
            o.gaps[i] = (p[0] - q[0]).hypot(p[1] - q[1]);
        }
        energy += 0.5 * link.mass * (s.vel[i][0].powi(2) + s.vel[i][1].powi(2))
            + 0.5 * link.inertia * s.w[i] * s.w[i]
            - link.mass * (gx * s.c[i][0] + gy * s.c[i][1]);
    }
    o.energy = energy;
}
