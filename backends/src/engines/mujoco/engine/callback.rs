//! The forces MuJoCo cannot model, added in its passive-force callback
//! `mjcb_passive`: MuJoCo calls it at the end of every `mj_passive`, that
//! is in every forward pass — once per RK4 stage, at that stage's state and
//! time — and the forces it adds to `qfrc_passive` enter that stage's
//! accelerations.
//!
//! * The muscles: joint `i`'s opening torque `τ_i` is the generalised force
//!   on `q_i = θ_i − π` (docs/model.md §2). A pair's comes from trilimb's
//!   pair, at the muscles' internal states (a Hill fibre's length, an
//!   activation): the engine and the plugin step those by explicit Euler
//!   at the rates of the step's start, `s(t) = s_n + (t − t_n) ṡ_n`
//!   through the step, which every stage of MuJoCo's integrator sees at
//!   its own time ([`Forces::begin_step`]); a muscle that spans joints is MuJoCo's tendon (`xml.rs`), whose
//!   length, rate and moment arms MuJoCo computed in this forward pass
//!   before the passive forces: its tension `F(x, v, a)` at `x = shift +
//!   L/s`, `v = L̇/s` adds `−F ∂L/∂q_j` at every joint.
//! * The model's damping: `−kτ ψ̇_k` on every link and `−kf v_k` at every
//!   link's centre, mapped by the chain's Jacobian: with `ψ_k = −π/2 +
//!   Σ_{j≤k} q_j`, the force on `q_i` is `Σ_{k≥i} (−kτ ψ̇_k + (−kf v_k) ·
//!   ∂c_k/∂ψ_i …)`, summed over the links below joint `i`.
//!
//! The callback is one C function for the process; each thread's run
//! enters a [`Scope`] naming its [`Forces`] and schedule piece, so runs on
//! rayon's threads do not see each other's muscles.

use crate::LimbModel;
use crate::dynamics::MuscleDrive;
use crate::schedule::Segment;
use mujoco_rs::mujoco_c::{mjData, mjModel, mjcb_passive};
use std::cell::{Cell, RefCell};
use std::f64::consts::PI;
use std::sync::Once;

/// What the callback needs of one model, and its scratch space.
pub(super) struct Forces<'m> {
    model: &'m LimbModel,
    drive: MuscleDrive<'m>,
    /// Per spanning muscle: `x − L/s` of its tendon.
    shift: Vec<f64>,
    /// The muscles' internal states through the step under way.
    step: RefCell<Step>,
    scratch: RefCell<Scratch>,
}

/// The muscles' internal states (the drive's layout) through one step:
/// `s(t) = start + (t − t0) rate`.
struct Step {
    t0: f64,
    start: Vec<f64>,
    rate: Vec<f64>,
    /// `s(t)` at the stage being computed.
    now: Vec<f64>,
}

/// MuJoCo's tendons in this forward pass: lengths (m), rates (m/s), and
/// the sparse Jacobian `∂L/∂q` (m), row `t` at `adr[t]..adr[t] + nnz[t]`.
pub(super) struct Tendons<'d> {
    pub(super) length: &'d [f64],
    pub(super) velocity: &'d [f64],
    pub(super) nnz: &'d [i32],
    pub(super) adr: &'d [i32],
    pub(super) col: &'d [i32],
    pub(super) jac: &'d [f64],
}

struct Scratch {
    theta: Vec<f64>,
    omega: Vec<f64>,
    act: Vec<f64>,
    tau: Vec<f64>,
    /// The muscles' state rates (unused by the forces).
    rate: Vec<f64>,
    psi: Vec<f64>,
    psi_dot: Vec<f64>,
    /// Per link: the centre's velocity (m/s).
    vel: Vec<[f64; 2]>,
}

impl Scratch {
    /// The joint state `(θ, ω)` of MuJoCo's `(q, q̇)`, and the activations
    /// at `t` under `seg`.
    fn load(&mut self, seg: &Segment, t: f64, q: &[f64], qd: &[f64]) {
        for i in 0..q.len() {
            self.theta[i] = PI + q[i];
            self.omega[i] = qd[i];
        }
        seg.at(t, &mut self.act);
    }
}

impl<'m> Forces<'m> {
    pub(super) fn new(model: &'m LimbModel) -> Self {
        let n = model.n();
        let drive = MuscleDrive::new(model);
        let n_states = drive.n_states();
        Self {
            model,
            drive,
            shift: (model.spanning().iter())
                .map(|&k| super::xml::tendon_shift(model, k))
                .collect(),
            step: RefCell::new(Step {
                t0: 0.0,
                start: vec![0.0; n_states],
                rate: vec![0.0; n_states],
                now: vec![0.0; n_states],
            }),
            scratch: RefCell::new(Scratch {
                theta: vec![0.0; n],
                omega: vec![0.0; n],
                act: vec![0.0; model.n_muscles()],
                tau: vec![0.0; n],
                rate: vec![0.0; n_states],
                psi: vec![0.0; n],
                psi_dot: vec![0.0; n],
                vel: vec![[0.0; 2]; n],
            }),
        }
    }

    /// How many internal states the muscles have.
    pub(super) fn n_states(&self) -> usize {
        self.drive.n_states()
    }

    /// The muscles' states a run begins with: its own, or their rest
    /// states at its start, as every engine begins it.
    pub(super) fn initial_state(&self, run: &crate::Run) -> Vec<f64> {
        self.drive.initial_state(run)
    }

    /// The muscles' rest states at joint angles `theta` under `act`.
    pub(super) fn rest_states(&self, theta: &[f64], act: &[f64]) -> Vec<f64> {
        self.drive.initial_states(theta, act)
    }

    /// A step begins at time `t` from joint state `(q, q̇)` (MuJoCo's
    /// coordinates) and muscle states `states`, under `seg`: the muscles'
    /// state rates there are computed, and the forces of every stage of
    /// the step take the states at their own time, `s(t') = states +
    /// (t' − t) ṡ`. The index of the first rate that is not finite is an
    /// `Err`.
    pub(super) fn begin_step(
        &self,
        seg: &Segment,
        t: f64,
        q: &[f64],
        qd: &[f64],
        states: &[f64],
    ) -> Result<(), usize> {
        let s = &mut *self.scratch.borrow_mut();
        s.load(seg, t, q, qd);
        let step = &mut *self.step.borrow_mut();
        step.t0 = t;
        step.start.copy_from_slice(states);
        self.drive.pair_torques_of(
            &s.theta,
            &s.omega,
            &s.act,
            &step.start,
            &mut s.tau,
            &mut step.rate,
        );
        match step.rate.iter().position(|r| !r.is_finite()) {
            Some(i) => Err(i),
            None => Ok(()),
        }
    }

    /// Takes `other`'s step under way (a copy of MuJoCo's data).
    pub(super) fn copy_step(&self, other: &Forces) {
        let (to, from) = (&mut *self.step.borrow_mut(), &*other.step.borrow());
        to.t0 = from.t0;
        to.start.copy_from_slice(&from.start);
        to.rate.copy_from_slice(&from.rate);
    }

    /// The muscle states at the end of the step begun by
    /// [`begin_step`](Self::begin_step), `h` after its start, into
    /// `states` (explicit Euler).
    pub(super) fn end_step(&self, h: f64, states: &mut [f64]) {
        let step = self.step.borrow();
        for ((s, s0), r) in states.iter_mut().zip(&step.start).zip(&step.rate) {
            *s = s0 + h * r;
        }
    }

    /// Adds the generalised forces of `d`'s state and time under `seg` into
    /// its `qfrc_passive`, as [`Forces::add`].
    ///
    /// # Safety
    /// `m` and `d` belong together, `d`'s tendon quantities are computed (a
    /// forward pass past its velocities), and the chain has `nq = nv = n`.
    pub(super) unsafe fn add_to(
        &self,
        seg: &Segment,
        m: &mjModel,
        d: &mut mjData,
    ) -> Result<(), usize> {
        let (q, qd) = unsafe { coordinates(m, d) };
        let qfrc = unsafe { std::slice::from_raw_parts_mut(d.qfrc_passive, m.nv as usize) };
        let tendons = unsafe { tendons_of(m, d) };
        self.add(seg, d.time, q, qd, &tendons, qfrc)
    }

    /// Adds the generalised forces at joint state `(q, q̇)` and time `t`
    /// under `seg` into `qfrc`. `Err(j)` if joint `j` is outside its
    /// muscles' range (then nothing is added).
    fn add(
        &self,
        seg: &Segment,
        t: f64,
        q: &[f64],
        qd: &[f64],
        tendons: &Tendons,
        qfrc: &mut [f64],
    ) -> Result<(), usize> {
        let s = &mut *self.scratch.borrow_mut();
        let n = q.len();
        s.load(seg, t, q, qd);
        let step = &mut *self.step.borrow_mut();
        let dt = t - step.t0;
        for ((now, s0), r) in step.now.iter_mut().zip(&step.start).zip(&step.rate) {
            *now = s0 + dt * r;
        }
        self.drive.pair_torques_of(
            &s.theta,
            &s.omega,
            &s.act,
            &step.now,
            &mut s.tau,
            &mut s.rate,
        );
        let mut outside = self.drive.joint_outside(&s.theta);
        for (ti, &k) in self.model.spanning().iter().enumerate() {
            let m = &self.model.muscles()[k];
            let scale = m.path.scale();
            let x = self.shift[ti] + tendons.length[ti] / scale;
            let f = m.muscle.force(&trilimb_muscles::MuscleInput {
                length: x,
                velocity: tendons.velocity[ti] / scale,
                activation: s.act[k],
                state: &[],
            });
            let start = tendons.adr[ti] as usize;
            for e in start..start + tendons.nnz[ti] as usize {
                s.tau[tendons.col[e] as usize] -= f * tendons.jac[e];
            }
            let (lo, hi) = m.muscle.length_range();
            if outside.is_none() && !(x > lo && x < hi) {
                outside = Some(m.path.crossed()[0]);
            }
        }
        if let Some(j) = outside {
            return Err(j);
        }
        for (f, tau) in qfrc.iter_mut().zip(&s.tau) {
            *f += tau;
        }
        let (kf, ktau) = (self.model.kf(), self.model.ktau());
        if kf == 0.0 && ktau == 0.0 {
            return Ok(());
        }
        self.model.orientations(&s.theta, &mut s.psi);
        let mut acc = 0.0;
        for i in 0..n {
            acc += s.omega[i];
            s.psi_dot[i] = acc;
        }
        // ∂c_k/∂ψ_j: the lever from link j's pivot to link k's centre
        // along link j, turned by a quarter (e⊥ = (−sin ψ, cos ψ)).
        let links = self.model.links();
        let b = self.model.base_offset();
        let lever = |j: usize, k: usize| -> f64 {
            if j == k {
                if j == 0 { -b } else { links[j].com }
            } else if j == 0 {
                links[0].distal() - b
            } else {
                links[j].length
            }
        };
        let perp = |j: usize| [-s.psi[j].sin(), s.psi[j].cos()];
        for k in 0..n {
            let mut v = [0.0, 0.0];
            for j in 0..=k {
                let (e, r) = (perp(j), lever(j, k));
                v[0] += r * e[0] * s.psi_dot[j];
                v[1] += r * e[1] * s.psi_dot[j];
            }
            s.vel[k] = v;
        }
        // ψ_k depends on q_i for i ≤ k, so ∂ψ_j/∂q_i = 1 for j ≥ i.
        for (i, out) in qfrc.iter_mut().enumerate() {
            let mut f = 0.0;
            for k in i..n {
                f -= ktau * s.psi_dot[k];
                if kf != 0.0 {
                    for j in i..=k {
                        let (e, r) = (perp(j), lever(j, k));
                        f -= kf * (s.vel[k][0] * r * e[0] + s.vel[k][1] * r * e[1]);
                    }
                }
            }
            *out += f;
        }
        Ok(())
    }
}

/// The run a thread is stepping: its forces, its piece of the schedule, and
/// the first joint a stage found out of range.
struct Context {
    forces: *const Forces<'static>,
    seg: Segment,
    out_of_range: Cell<Option<usize>>,
    /// Set if the callback's body panicked: a panic must not unwind into
    /// MuJoCo's C frames (that aborts the process), so it is caught there
    /// and the run ends as a failure ([`Scope::panicked`]).
    panicked: Cell<bool>,
}

thread_local! {
    static CURRENT: Cell<*const Context> = const { Cell::new(std::ptr::null()) };
}

/// This thread's run, while it steps one piece of the schedule: the
/// callback reads it; dropping it ends it.
pub(super) struct Scope<'a> {
    context: Box<Context>,
    previous: *const Context,
    _borrows: std::marker::PhantomData<&'a Forces<'a>>,
}

impl<'a> Scope<'a> {
    /// Makes `forces` under `seg` this thread's run (the callback must be
    /// installed: [`install`]).
    pub(super) fn enter(forces: &'a Forces<'a>, seg: Segment) -> Self {
        let context = Box::new(Context {
            forces: (forces as *const Forces<'a>).cast(),
            seg,
            out_of_range: Cell::new(None),
            panicked: Cell::new(false),
        });
        let previous = CURRENT.with(|c| c.replace(&*context));
        Self {
            context,
            previous,
            _borrows: std::marker::PhantomData,
        }
    }

    /// Forgets a joint found out of range (before a step).
    pub(super) fn clear(&self) {
        self.context.out_of_range.set(None);
    }

    /// The first joint a stage of the last step found out of its range.
    pub(super) fn out_of_range(&self) -> Option<usize> {
        self.context.out_of_range.get()
    }

    /// Whether the callback panicked during this piece (it then added NaN
    /// forces, and the run must end as a failure).
    pub(super) fn panicked(&self) -> bool {
        self.context.panicked.get()
    }
}

impl Drop for Scope<'_> {
    fn drop(&mut self) {
        CURRENT.with(|c| c.set(self.previous));
    }
}

/// Installs, once per process and before any model is loaded, the passive
/// callback and a log hook: MuJoCo's messages go to the `log` crate (which
/// this program does not print), not to stdout and a `MUJOCO_LOG.TXT` in
/// the working directory — a run's divergence is its status instead.
pub(super) fn install() {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        // SAFETY: every use of MuJoCo goes through `Sim::new`, which calls
        // this first, so no thread uses MuJoCo while the globals are set;
        // the callback only reads its own thread's context.
        unsafe {
            mujoco_rs::logging::install_logging_hook();
            mjcb_passive = Some(passive);
        }
    });
}

/// `mjcb_passive`: adds this thread's run's forces to `qfrc_passive`.
unsafe extern "C" fn passive(m: *const mjModel, d: *mut mjData) {
    let Some(context) = CURRENT.with(|c| unsafe { c.get().as_ref() }) else {
        // Not one of trilimb's runs: add nothing.
        return;
    };
    // A panic must not unwind into MuJoCo's C frames: caught here, it
    // poisons the forces (NaN) and marks the run, which ends as a failure.
    let body = std::panic::AssertUnwindSafe(|| {
        // SAFETY: MuJoCo passes a valid model and data, whose tendons this
        // forward pass computed before the passive forces; the chain has
        // nq = nv = n (checked when the model is built); the context
        // outlives the step that calls this.
        let (m, d) = unsafe { (&*m, &mut *d) };
        let (forces, seg) = unsafe { (&*context.forces, &context.seg) };
        if let Err(j) = unsafe { forces.add_to(seg, m, d) }
            && context.out_of_range.get().is_none()
        {
            context.out_of_range.set(Some(j));
        }
    });
    if std::panic::catch_unwind(body).is_err() {
        context.panicked.set(true);
        // SAFETY: as above.
        let (m, d) = unsafe { (&*m, &mut *d) };
        let qfrc = unsafe { std::slice::from_raw_parts_mut(d.qfrc_passive, m.nv as usize) };
        qfrc.fill(f64::NAN);
    }
}

/// MuJoCo's joint coordinates `q = θ − π` of `d` and their rates.
///
/// # Safety
/// `m` and `d` belong together, and the chain has `nq = nv`.
pub(super) unsafe fn coordinates<'d>(m: &mjModel, d: &mjData) -> (&'d [f64], &'d [f64]) {
    let n = m.nv as usize;
    unsafe {
        (
            std::slice::from_raw_parts(d.qpos, n),
            std::slice::from_raw_parts(d.qvel, n),
        )
    }
}

/// The tendon arrays of `m` and `d` as slices.
///
/// # Safety
/// `m` and `d` belong together, and `d`'s tendon quantities are computed.
pub(super) unsafe fn tendons_of<'d>(m: &'d mjModel, d: &'d mjData) -> Tendons<'d> {
    let nt = m.ntendon as usize;
    let nj = m.nJten as usize;
    let slice = |p: *const f64, len: usize| -> &'d [f64] {
        if len == 0 {
            &[]
        } else {
            unsafe { std::slice::from_raw_parts(p, len) }
        }
    };
    let ints = |p: *const i32, len: usize| -> &'d [i32] {
        if len == 0 {
            &[]
        } else {
            unsafe { std::slice::from_raw_parts(p, len) }
        }
    };
    Tendons {
        length: slice(d.ten_length, nt),
        velocity: slice(d.ten_velocity, nt),
        nnz: ints(m.ten_J_rownnz, nt),
        adr: ints(m.ten_J_rowadr, nt),
        col: ints(m.ten_J_colind, nj),
        jac: slice(d.ten_J, nj),
    }
}
