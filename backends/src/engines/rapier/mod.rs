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
//! velocity cap. The step is `FixedStepSettings::dt`, shortened so that samples
//! and schedule breakpoints fall on step ends; `FixedStepSettings::substeps` is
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
use crate::fixed_step::{FixedStepEngine, Stop, crossing};
use crate::model::{BASE_ORIENTATION, wrap_joint_angle};
use crate::path::PathKind;
use crate::record::Observation;
use crate::schedule::Segment;
use crate::{
    Backend, BackendError, LimbModel, LimbState, NewtonEuler, Run, StateVariable, Trajectory,
};
use rapier::prelude::*;
use std::f64::consts::PI;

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
        joint_springs: false,
        settings: &[],
        static_optimization: false,
        paths: &PathKind::ALL,
        exports: &[],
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
    ip.dt = run.solver.fixed.dt as Real;
    ip.num_solver_iterations = run.solver.fixed.substeps;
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
    let chain = build(model, &run.initial, joints, run)?;
    let mut stepper = Stepper::new(model, run, chain);
    crate::fixed_step::drive(model, run, &mut stepper, joints == JointKind::Impulse)
}

/// The rapier world as the fixed-step driver steps it: the muscle torques
/// are computed from the joint state at every step's start and applied as
/// couples, and the muscles' states are stepped by explicit Euler beside
/// the bodies.
struct Stepper<'m> {
    model: &'m LimbModel,
    drive: MuscleDrive<'m>,
    chain: Chain,
    /// The bodies as last read.
    snap: Snapshot,
    /// Whether `snap` is the state the run ends on (not to be read again).
    ended: bool,
    states: Vec<f64>,
    /// The last state found inside every joint's range: bodies, muscles.
    inside: (Snapshot, Vec<f64>),
    tau: Vec<f64>,
    act: Vec<f64>,
    rate: Vec<f64>,
}

impl<'m> Stepper<'m> {
    fn new(model: &'m LimbModel, run: &Run, chain: Chain) -> Self {
        let drive = MuscleDrive::new(model);
        let states = drive.initial_state(run);
        let snap = chain.snapshot();
        Self {
            model,
            chain,
            inside: (snap.clone(), states.clone()),
            snap,
            ended: false,
            tau: vec![0.0; model.n() + 1],
            act: vec![0.0; model.n_muscles()],
            rate: vec![0.0; states.len()],
            states,
            drive,
        }
    }
}

impl FixedStepEngine for Stepper<'_> {
    fn muscle_state(&self) -> &[f64] {
        &self.states
    }

    fn read(&mut self, x: &mut [f64]) -> Result<(), StateVariable> {
        self.chain.read(&mut self.snap);
        if let Some(variable) = self.snap.first_non_finite() {
            return Err(variable);
        }
        let n = self.model.n();
        let (theta, rest) = x.split_at_mut(n);
        let (omega, s) = rest.split_at_mut(n);
        self.snap.joints(theta, omega);
        s.copy_from_slice(&self.states);
        Ok(())
    }

    /// The torques at the step's start: a joint out of range (the muscle
    /// drive's error) was crossed in the last step, and torques or
    /// muscle-state rates that are not finite stop the run before rapier
    /// gets them (its impulse solver would leave such a body where it is,
    /// and not say so).
    fn prepare(
        &mut self,
        t: f64,
        h: f64,
        seg: &Segment,
        x: &[f64],
        inside: &[f64],
    ) -> Result<Option<Stop>, BackendError> {
        let n = self.model.n();
        let (theta, omega) = (&x[..n], &x[n..2 * n]);
        seg.at(t, &mut self.act);
        let torques = self.drive.torques(
            theta,
            omega,
            &self.act,
            &self.states,
            &mut self.tau[..n],
            &mut self.rate,
        );
        if let Err(joint) = torques {
            let fraction = crossing(self.model, joint, inside[joint], theta[joint]);
            return Ok(Some(Stop::JointLimit { joint, fraction }));
        }
        let bad = self.tau[..n]
            .iter()
            .position(|x| !x.is_finite())
            .map(StateVariable::Rate)
            .or_else(|| {
                self.rate
                    .iter()
                    .position(|x| !x.is_finite())
                    .map(StateVariable::MuscleState)
            });
        if let Some(variable) = bad {
            return Ok(Some(Stop::NonFinite(variable)));
        }
        for (s, r) in self.states.iter_mut().zip(&self.rate) {
            *s += h * r;
        }
        self.tau[n] = 0.0;
        let (ktau, kf) = (self.model.ktau(), self.model.kf());
        for i in 0..n {
            let rb = &mut self.chain.world.bodies[self.chain.links[i]];
            rb.reset_torques(false);
            rb.reset_forces(false);
            let couple = self.tau[i] - self.tau[i + 1] - ktau * self.snap.w[i];
            rb.add_torque(couple as Real, false);
            if kf != 0.0 {
                let f = [-kf * self.snap.vel[i][0], -kf * self.snap.vel[i][1]];
                rb.add_force(v(f[0], f[1]), false);
            }
        }
        Ok(None)
    }

    fn mark_inside(&mut self, _x: &[f64]) {
        self.inside.0.copy_from(&self.snap);
        self.inside.1.copy_from_slice(&self.states);
    }

    fn step(&mut self, _t: f64, h: f64, _before: &[f64]) -> Result<Option<Stop>, BackendError> {
        self.chain.world.integration_parameters.dt = h as Real;
        self.chain.world.step();
        Ok(None)
    }

    fn end_on(&mut self, inside: bool) {
        if inside {
            self.snap.copy_from(&self.inside.0);
            self.states.copy_from_slice(&self.inside.1);
            self.ended = true;
        }
    }

    fn observe(&mut self, obs: &mut Observation) -> Result<(), StateVariable> {
        if !self.ended {
            self.chain.read(&mut self.snap);
        }
        if let Some(variable) = self.snap.first_non_finite() {
            return Err(variable);
        }
        observe(self.model, &self.drive, &self.snap, &self.states, obs);
        Ok(())
    }

    fn final_state(&mut self) -> LimbState {
        if !self.ended {
            self.chain.read(&mut self.snap);
        }
        let n = self.model.n();
        let (mut theta, mut omega) = (vec![0.0; n], vec![0.0; n]);
        self.snap.joints(&mut theta, &mut omega);
        LimbState {
            theta,
            omega,
            muscle_state: self.states.clone(),
        }
    }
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
