//! `opensim`: the limb in OpenSim 4.6, integrated by its `Manager`
//! (docs/backends.md). Optional: available after
//! `bash scripts/setup-opensim.sh`, which makes a Python venv under
//! `.opensim/` with `opensim==4.6` from PyPI. The wheel has no C++ headers,
//! so the engine is a pool of Python workers (`worker.py` beside this file,
//! one per thread, started once per command) speaking JSON lines
//! (`worker.rs`).
//!
//! The model is generated from the [`LimbModel`]: pin joints whose
//! coordinate is `q = θ − π`, each link a body with its mass and the rod's
//! inertia `m L²/12` about its centre, gravity, and for `kf`, `kτ` a
//! damping-only bushing between the ground and each centre of mass. Each
//! joint's muscle pair is one `ExpressionBasedCoordinateForce`, the
//! opening torque `r (F_B − F_A)` written from the muscles' [`MuscleSpec`]
//! (fl, fv, fpe), rebuilt for each piece of the activation schedule. Only
//! Voigt muscles fit such an expression: Hill tendons and activation
//! dynamics are refused, and so is a ramped schedule (an expression sees
//! `q` and `q̇`, not time).
//!
//! Settings: `opensim@integrator=rk-merson|rk-feldberg|rk3|cpodes|
//! semi-explicit-euler2|verlet` (Runge–Kutta–Merson by default) and
//! `opensim@accuracy=…` (default: the run's `rtol`), and for the static
//! optimisation `opensim@max-iterations=…` (Ipopt's, default 1000). Samples are taken on
//! the run's grid by integrating to each sample time. A joint reaching its
//! muscles' range, or the state entering a capture region, is located by
//! bisection between samples (to 1e-10 s), since OpenSim reports neither.

mod worker;
pub use worker::{IDLE_VAR, workers};

use super::{Capabilities, Joints, Registration, Setting, Stepping, Unavailable};
use crate::path::PathKind;
use crate::record::{Observation, Recorder};
use crate::{
    Backend, BackendError, Cost, ExportFormat, LimbModel, LimbState, ReducedEquations, Run,
    RunStatus, Trajectory,
};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use trilimb_muscles::MuscleSpec;

/// The OpenSim release the worker speaks to (scripts/setup-opensim.sh
/// installs it).
pub const OPENSIM_VERSION: &str = "4.6";

/// The environment variable naming the Python interpreter to run the
/// worker with, instead of `.opensim/venv/bin/python`.
pub const PYTHON_VAR: &str = "TRILIMB_OPENSIM_PYTHON";

/// OpenSim's entry in the registry: available where the venv is set up.
pub(crate) const REGISTRATION: Registration = Registration {
    name: "opensim",
    build,
    crates: &[],
    found: Some(found),
};

const SETUP: &str = "bash scripts/setup-opensim.sh";

fn build() -> Result<Box<dyn Backend>, Unavailable> {
    python()?;
    Ok(Box::new(OpenSim::default()))
}

/// The Python that runs the worker, found at run time (never through a
/// path compiled into the binary, so a copied binary finds it too):
/// [`PYTHON_VAR`]; else the venv scripts/setup-opensim.sh made (marked
/// `.opensim/ready` once `import opensim` works) in the first directory
/// that has one among the binary's directory and its parents (a build in
/// the working tree), then the current directory and its parents. Cheap:
/// nothing is started.
pub(crate) fn python() -> Result<PathBuf, Unavailable> {
    python_and_source().map(|(p, _)| p)
}

/// [`python`], and where it was found, in words (`list` prints it).
fn python_and_source() -> Result<(PathBuf, String), Unavailable> {
    if let Some(p) = std::env::var_os(PYTHON_VAR) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            let shown = format!("{} (from {PYTHON_VAR})", p.display());
            Ok((p, shown))
        } else {
            Err(Unavailable {
                reason: format!("{PYTHON_VAR} = {} is not a file", p.display()),
                setup: SETUP,
            })
        };
    }
    let exe = std::env::current_exe().ok();
    let cwd = std::env::current_dir().ok();
    let places = [
        (exe.as_deref().and_then(Path::parent), "next to the binary"),
        (cwd.as_deref(), "in the working tree"),
    ];
    for (start, how) in places {
        for dir in start.into_iter().flat_map(Path::ancestors) {
            let python = dir.join(".opensim/venv/bin/python");
            if dir.join(".opensim/ready").is_file() && python.is_file() {
                let shown = format!("{} ({how})", python.display());
                return Ok((python, shown));
            }
        }
    }
    Err(Unavailable {
        reason: format!(
            "OpenSim is not set up on this machine (no .opensim/ready beside the binary or in the working tree, and no {PYTHON_VAR})"
        ),
        setup: SETUP,
    })
}

/// Where the worker's Python was found, for `list`.
fn found() -> Option<String> {
    python_and_source()
        .ok()
        .map(|(_, shown)| format!("python {shown}"))
}

/// OpenSim's integrators, by the names variants use.
const INTEGRATORS: [&str; 6] = [
    "rk-merson",
    "rk-feldberg",
    "rk3",
    "cpodes",
    "semi-explicit-euler2",
    "verlet",
];

/// Ipopt's iterations per posture in OpenSim's StaticOptimization, as
/// OpenSim's own examples set it. On the report's maps every answer
/// that converges does so within 150 (docs/backends.md, "Static
/// optimisation"), while an infeasible posture can take all of them.
const MAX_ITERATIONS: u32 = 1000;

static SETTINGS: [Setting; 3] = [
    Setting {
        key: "integrator",
        choices: &INTEGRATORS,
        default: "rk-merson",
        range: None,
    },
    Setting {
        key: "accuracy",
        choices: &[],
        default: "the run's rtol",
        range: Some((1e-14, 0.1)),
    },
    Setting {
        key: "max-iterations",
        choices: &[],
        default: "1000",
        range: Some((1.0, 1e5)),
    },
];

/// The OpenSim backend with its settings.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenSim {
    /// One of the integrator names above.
    integrator: &'static str,
    /// The Manager's accuracy; `None`: the run's `rtol`.
    accuracy: Option<f64>,
    /// Ipopt's iterations per posture in the static optimisation.
    max_iterations: u32,
}

impl Default for OpenSim {
    fn default() -> Self {
        Self {
            integrator: INTEGRATORS[0],
            accuracy: None,
            max_iterations: MAX_ITERATIONS,
        }
    }
}

impl Backend for OpenSim {
    fn name(&self) -> &'static str {
        REGISTRATION.name
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            stepping: Stepping::OwnIntegrators,
            muscle_state: false,
            joints: Joints::Exact,
            joint_springs: false,
            settings: &SETTINGS,
            static_optimization: true,
            // One coordinate force per joint's pair, OpenSim's own
            // point-to-point force for a two-point muscle, and a path force
            // along a function-based path for one on constant arms
            // (docs/backends.md).
            paths: &PathKind::ALL,
            exports: &[ExportFormat::Osim],
        }
    }

    fn check(&self, model: &LimbModel, run: &Run) -> Result<(), BackendError> {
        self.prepare(model, run).map(|_| ())
    }

    fn simulate(&self, model: &LimbModel, run: &Run) -> Result<Trajectory, BackendError> {
        let (limb, pieces) = self.prepare(model, run)?;
        simulate(self, model, run, limb, pieces)
    }

    fn static_optimization(
        &self,
        model: &LimbModel,
        postures: &[Vec<f64>],
    ) -> Result<Vec<Option<Vec<f64>>>, BackendError> {
        static_optimization(model, postures, self.max_iterations)
    }

    fn export(
        &self,
        scenario: &crate::scenario::Scenario,
        activation: &[f64],
        format: ExportFormat,
    ) -> Result<String, BackendError> {
        let (model, name) = (scenario.model(), scenario.name());
        crate::export::check(&self.capabilities(), format, model)?;
        let answer = worker::ask(&json!({
            "kind": "export",
            "model": model_request(model)?,
            "activation": activation,
            "name": name,
        }))?;
        answer["osim"]
            .as_str()
            .map(str::to_string)
            .ok_or_else(|| garbled("osim"))
    }

    fn with_setting(&self, key: &str, value: &str) -> Result<Box<dyn Backend>, BackendError> {
        let mut out = self.clone();
        match key {
            "integrator" => match INTEGRATORS.iter().find(|i| **i == value) {
                Some(i) => out.integrator = i,
                None => {
                    return Err(BackendError::Unknown {
                        kind: "integrator of opensim".into(),
                        name: value.into(),
                        known: INTEGRATORS.join(", "),
                    });
                }
            },
            "accuracy" => match value.parse::<f64>() {
                Ok(x) if SETTINGS[1].admits(value) => out.accuracy = Some(x),
                _ => {
                    return Err(BackendError::InvalidParameter {
                        field: "opensim@accuracy".into(),
                        value: value.parse().unwrap_or(f64::NAN),
                        allowed: "in [1e-14, 0.1]",
                    });
                }
            },
            "max-iterations" => match value.parse::<u32>() {
                Ok(n) if SETTINGS[2].admits(value) => out.max_iterations = n,
                _ => {
                    return Err(BackendError::InvalidParameter {
                        field: "opensim@max-iterations".into(),
                        value: value.parse().unwrap_or(f64::NAN),
                        allowed: "a whole number in [1, 100000]",
                    });
                }
            },
            _ => {
                return Err(BackendError::Unknown {
                    kind: "setting of opensim".into(),
                    name: key.into(),
                    known: "integrator, accuracy, max-iterations".into(),
                });
            }
        }
        Ok(Box::new(out))
    }
}

impl OpenSim {
    /// [`Backend::check`]'s refusals, and what passing them gives: the
    /// limb and the schedule's pieces as the worker reads them.
    fn prepare(&self, model: &LimbModel, run: &Run) -> Result<(Value, Vec<Value>), BackendError> {
        run.validate(model)?;
        self.capabilities().check_model(model)?;
        Ok((model_request(model)?, pieces(run)?))
    }
}

/// A Voigt or exponential muscle's parameters as the worker reads them, or
/// the refusal.
fn muscle(m: &dyn trilimb_muscles::Muscle) -> Result<Value, BackendError> {
    match m.spec() {
        Some(spec @ (MuscleSpec::Voigt(_) | MuscleSpec::Exponential(_))) => {
            serde_json::to_value(spec).map_err(|e| BackendError::Engine {
                engine: REGISTRATION.name,
                problem: e.to_string(),
            })
        }
        _ => Err(BackendError::Unsupported {
            what: "muscles other than Voigt's and the exponential one (Hill tendons, activation dynamics, a model without a spec)",
            instead: "an engine that calls Rust (`trilimb list`)".into(),
        }),
    }
}

/// The limb as the worker builds it: each joint's pair with its muscles'
/// indices, each two-point muscle with its attachments (a link's index,
/// or -1 for the ground, and the point in that body's trilimb frame), and
/// each muscle on constant arms with its own coordinate's offset and
/// coefficients (`x = offset + Σ c_j θ_j`).
pub(crate) fn model_request(model: &LimbModel) -> Result<Value, BackendError> {
    let mut joints = Vec::new();
    for (j, p) in model.joint_pairs().iter().enumerate() {
        let Some(p) = p else { continue };
        joints.push(json!({
            "joint": j,
            "muscles": p.muscles,
            "r": p.pair.moment_arm(),
            "flexor": muscle(p.pair.flexor())?,
            "extensor": muscle(p.pair.extensor())?,
        }));
    }
    let end = |a: crate::Attachment| {
        json!({
            "link": match a.body {
                crate::Body::Ground => -1,
                crate::Body::Link(i) => i as i64,
            },
            "point": a.point,
        })
    };
    let mut spanning = Vec::new();
    for &k in model.spanning() {
        let m = &model.muscles()[k];
        let mut entry = json!({
            "muscle": k,
            "spec": muscle(m.muscle.as_ref())?,
            "scale": m.path.scale(),
            "range": m.muscle.length_range(),
            "first_joint": m.path.crossed()[0],
        });
        match (m.path.attachments(), m.path.linear()) {
            (Some((origin, insertion)), _) => {
                entry["origin"] = end(origin);
                entry["insertion"] = end(insertion);
            }
            (None, Some((offset, coefficients))) => {
                entry["offset"] = json!(offset);
                entry["coefficients"] = json!(coefficients);
            }
            (None, None) => unreachable!("a path is linear or between two points"),
        }
        spanning.push(entry);
    }
    Ok(json!({
        "links": model.links().iter().map(|l| json!({
            "mass": l.mass, "length": l.length, "com": l.com, "inertia": l.inertia,
        })).collect::<Vec<_>>(),
        "base_offset": model.base_offset(),
        "gravity": model.gravity(),
        "kf": model.kf(),
        "ktau": model.ktau(),
        "ranges": model.joint_ranges(),
        "muscles": model.n_muscles(),
        "joints": joints,
        "spanning": spanning,
    }))
}

/// The schedule's pieces up to the run's end, each with its constant
/// activations; a ramp is refused.
fn pieces(run: &Run) -> Result<Vec<Value>, BackendError> {
    let mut out = Vec::new();
    for seg in run.activation.segments() {
        if seg.t0 >= run.duration {
            break;
        }
        if seg.slope.iter().any(|s| *s != 0.0) {
            return Err(BackendError::Unsupported {
                what: "ramped activation schedules (an OpenSim expression sees q and q̇, not time)",
                instead: "a schedule that holds each piece, or another engine".into(),
            });
        }
        // One activation per muscle, in the model's order.
        out.push(json!({"t0": seg.t0, "t1": seg.t1.min(run.duration), "a": seg.a0}));
    }
    Ok(out)
}

fn simulate(
    engine: &OpenSim,
    model: &LimbModel,
    run: &Run,
    limb: Value,
    pieces: Vec<Value>,
) -> Result<Trajectory, BackendError> {
    let start = std::time::Instant::now();
    let n = model.n();
    let answer = worker::ask(&simulate_request(engine, run, limb, pieces))?;
    let (time, theta, omega) = samples(&answer, run, n)?;
    let status = end_status(&answer, run, n)?;
    let equations = ReducedEquations::new(model);
    let mut rec = Recorder::new(n, false, run);
    let mut obs = Observation::new(n, false);
    let mut y = vec![0.0; 2 * n];
    let last = time.len() - 1;
    // Held at rest from its last sample: that state again at every sample
    // to the end, as the fixed-step driver holds a run.
    let at_rest = at_rest(&answer, run, &status, time[last])?;
    let held: Vec<f64> = at_rest.map_or_else(Vec::new, |t| {
        crate::record::held_samples(run, time.len() as u64, t).collect()
    });
    for (k, &t) in time.iter().enumerate() {
        y[..n].copy_from_slice(&theta[k]);
        y[n..].copy_from_slice(&omega[k]);
        crate::integrate::Observe::observe(&equations, &y, &mut obs);
        rec.record(t, &obs, k == last && held.is_empty());
    }
    for (i, &t) in held.iter().enumerate() {
        rec.record(t, &obs, i + 1 == held.len());
    }
    let mut traj = rec.finish();
    traj.diagnostics.at_rest = at_rest;
    traj.final_state = LimbState {
        theta: theta[last].clone(),
        omega: omega[last].clone(),
        muscle_state: Vec::new(),
    };
    traj.status = status;
    let count = |key: &str| answer["cost"][key].as_u64().unwrap_or(0);
    traj.cost = Cost {
        rhs_evals: count("rhs_evals"),
        steps: count("steps"),
        rejected: count("rejected"),
        jacobians: 0,
        wall_s: start.elapsed().as_secs_f64(),
    };
    Ok(traj)
}

/// worker.py's `simulate` request: the limb, the run, its pieces of
/// activation and its capture regions.
fn simulate_request(engine: &OpenSim, run: &Run, limb: Value, pieces: Vec<Value>) -> Value {
    let regions: Vec<Value> = run
        .stop
        .iter()
        .flat_map(|s| &s.regions)
        .map(|r| {
            json!({
                "centre": r.centre(),
                "metric": r.metric().transpose().as_slice(),
                "level": r.level(),
            })
        })
        .collect();
    json!({
        "kind": "simulate",
        "model": limb,
        "run": {
            "theta0": run.initial.theta,
            "omega0": run.initial.omega,
            "duration": run.duration,
            "sample_interval": run.sample_interval,
            "pieces": pieces,
            "accuracy": engine.accuracy.unwrap_or(run.solver.adaptive.rtol),
            "integrator": engine.integrator,
            "max_steps": run.solver.max_steps,
            "regions": regions,
            "rest": run.solver.fixed.rest_tolerance.map(|tolerance| json!({
                "tolerance": tolerance,
                "window": crate::AT_REST_WINDOW.max(run.sample_interval),
            })),
        },
    })
}

/// The answer's `at_rest`: the time of its last sample, where the run asked
/// for the at-rest hold and finished there before its end; `None` where it
/// ran to its end.
fn at_rest(
    answer: &Value,
    run: &Run,
    status: &RunStatus,
    last: f64,
) -> Result<Option<f64>, BackendError> {
    match &answer["at_rest"] {
        Value::Null => Ok(None),
        v => v
            .as_f64()
            .filter(|&t| {
                t == last
                    && t < run.duration
                    && run.solver.fixed.rest_tolerance.is_some()
                    && status.is_finished()
            })
            .map(Some)
            .ok_or_else(|| garbled("at_rest")),
    }
}

/// An answer's field that is missing or out of its range.
fn garbled(what: &str) -> BackendError {
    BackendError::Worker {
        engine: REGISTRATION.name,
        problem: format!("its answer has no valid `{what}`"),
    }
}

/// The answer's samples `(t, θ, ω)`, each checked: `n` angles per sample,
/// times in order within the run.
#[allow(clippy::type_complexity)]
fn samples(
    answer: &Value,
    run: &Run,
    n: usize,
) -> Result<(Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>), BackendError> {
    let floats =
        |v: &Value| -> Option<Vec<f64>> { v.as_array()?.iter().map(|x| x.as_f64()).collect() };
    let rows = |key: &str| -> Result<Vec<Vec<f64>>, BackendError> {
        answer[key]
            .as_array()
            .and_then(|a| a.iter().map(floats).collect::<Option<Vec<_>>>())
            .filter(|r| r.iter().all(|x| x.len() == n))
            .ok_or_else(|| garbled(key))
    };
    let time = floats(&answer["t"]).ok_or_else(|| garbled("t"))?;
    let (theta, omega) = (rows("theta")?, rows("omega")?);
    if theta.len() != time.len() || omega.len() != time.len() || time.is_empty() {
        return Err(garbled("t"));
    }
    if time.windows(2).any(|w| w[1] < w[0])
        || time
            .iter()
            .any(|&t| !(0.0..=run.duration * (1.0 + 1e-9)).contains(&t))
    {
        return Err(garbled("t"));
    }
    Ok((time, theta, omega))
}

/// The answer's `end` as a status. Every field of the end is checked before
/// it is used: an index in range, a time in the run, a reason the protocol
/// names.
fn end_status(answer: &Value, run: &Run, n: usize) -> Result<RunStatus, BackendError> {
    let end = &answer["end"];
    let at = || {
        end["t"]
            .as_f64()
            .filter(|t| (0.0..=run.duration * (1.0 + 1e-9)).contains(t))
            .ok_or_else(|| garbled("end.t"))
    };
    let index = |key: &str, below: usize| {
        end[key]
            .as_u64()
            .map(|i| i as usize)
            .filter(|&i| i < below)
            .ok_or_else(|| garbled(&format!("end.{key}")))
    };
    let regions = run.stop.as_deref().map_or(0, |s| s.regions.len());
    Ok(match end["status"].as_str() {
        Some("finished") => RunStatus::Finished,
        Some("joint_limit") => RunStatus::JointLimit {
            t: at()?,
            joint: index("joint", n)?,
        },
        Some("settled") => RunStatus::Settled {
            t: at()?,
            region: index("region", regions)?,
        },
        // Why the integration failed is a field of the protocol, never read
        // off the message.
        Some("failed") => match end["reason"].as_str() {
            Some("max_steps") => RunStatus::MaxSteps { t: at()? },
            Some("non_finite") => RunStatus::NonFinite {
                t: at()?,
                variable: crate::StateVariable::of_index(index("variable", 2 * n)?, n),
            },
            Some("integrator") => RunStatus::StepSizeUnderflow { t: at()? },
            _ => return Err(garbled("end.reason")),
        },
        _ => return Err(garbled("end.status")),
    })
}

/// OpenSim's StaticOptimization at each posture (an `AnalyzeTool` with
/// two `CoordinateActuator`s per joint of pairs and a `PathActuator` per
/// two-point muscle, worker.py's `statics`), in one request per worker: the
/// postures are split between the threads; Ipopt takes at most
/// `max_iterations` per posture. One activation per muscle.
fn static_optimization(
    model: &LimbModel,
    postures: &[Vec<f64>],
    max_iterations: u32,
) -> Result<Vec<Option<Vec<f64>>>, BackendError> {
    let n = model.n();
    let muscles = model.n_muscles();
    for (k, p) in postures.iter().enumerate() {
        if p.len() != n {
            return Err(BackendError::SizeMismatch {
                what: format!("posture {k}"),
                got: p.len(),
                expected: n,
                rule: "one angle per joint",
            });
        }
        if let Some(j) = model.first_joint_out_of_range(p) {
            let (lo, hi) = model.joint_range(j);
            return Err(BackendError::JointOutOfRange {
                joint: j,
                angle: p[j],
                lo,
                hi,
            });
        }
    }
    let request = model_request(model)?;
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let chunk = postures.len().div_ceil(threads).max(1);
    type Answers = Vec<Option<Vec<f64>>>;
    let parts: Vec<Result<Answers, BackendError>> = std::thread::scope(|s| {
        let handles: Vec<_> = postures
            .chunks(chunk)
            .map(|part| {
                let request = &request;
                s.spawn(move || {
                    let answer = worker::ask(&json!({
                        "kind": "statics",
                        "model": request,
                        "postures": part,
                        "max_iterations": max_iterations,
                    }))?;
                    let garbled = || BackendError::Worker {
                        engine: REGISTRATION.name,
                        problem: "its statics answer has no valid `activation`".into(),
                    };
                    let rows = answer["activation"].as_array().ok_or_else(garbled)?;
                    if rows.len() != part.len() {
                        return Err(garbled());
                    }
                    rows.iter()
                        .map(|row| {
                            if row.is_null() {
                                return Ok(None);
                            }
                            let values = row.as_array().ok_or_else(garbled)?;
                            let act = values
                                .iter()
                                // OpenSim's controls keep their sign
                                // (`-0.0` on a bound): activations are
                                // the magnitudes.
                                .map(|v| v.as_f64().filter(|a| a.is_finite()).map(f64::abs))
                                .collect::<Option<Vec<_>>>()
                                .filter(|a| a.len() == muscles)
                                .ok_or_else(garbled)?;
                            Ok(Some(act))
                        })
                        .collect()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(BackendError::Worker {
                        engine: REGISTRATION.name,
                        problem: "a thread asking it panicked".into(),
                    })
                })
            })
            .collect()
    });
    let mut out = Vec::with_capacity(postures.len());
    for p in parts {
        out.extend(p?);
    }
    Ok(out)
}

/// One spanning muscle's path as OpenSim computes it (a `GeometryPath`
/// between two points, or a `FunctionBasedPath` on constant arms).
#[derive(Debug, Clone, PartialEq)]
pub struct PathGeometry {
    /// Its length `s x` (m).
    pub length: f64,
    /// `∂(s x)/∂θ_j` at every joint (m): minus OpenSim's moment arm, which
    /// is `−∂L/∂q`.
    pub moment_arms: Vec<f64>,
}

/// OpenSim's own geometry of `model`'s spanning muscles (in
/// [`LimbModel::spanning`]'s order) at each of `postures` (rad), to set
/// beside trilimb's paths.
pub fn path_geometry(
    model: &LimbModel,
    postures: &[Vec<f64>],
) -> Result<Vec<Vec<PathGeometry>>, BackendError> {
    OpenSim::default().capabilities().check_model(model)?;
    let answer = worker::ask(&json!({
        "kind": "paths",
        "model": model_request(model)?,
        "postures": postures,
    }))?;
    let garbled = || BackendError::Worker {
        engine: REGISTRATION.name,
        problem: "its paths answer has no valid `paths`".into(),
    };
    let rows = answer["paths"].as_array().ok_or_else(garbled)?;
    if rows.len() != postures.len() {
        return Err(garbled());
    }
    let n = model.n();
    rows.iter()
        .map(|row| {
            let row = row.as_array().ok_or_else(garbled)?;
            if row.len() != model.spanning().len() {
                return Err(garbled());
            }
            row.iter()
                .map(|p| {
                    let length = p["length"].as_f64().filter(|x| x.is_finite());
                    let arms: Option<Vec<f64>> = p["moment_arms"].as_array().and_then(|a| {
                        a.iter()
                            .map(|x| x.as_f64().filter(|x| x.is_finite()).map(|x| -x))
                            .collect()
                    });
                    match (length, arms) {
                        (Some(length), Some(moment_arms)) if moment_arms.len() == n => {
                            Ok(PathGeometry {
                                length,
                                moment_arms,
                            })
                        }
                        _ => Err(garbled()),
                    }
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_static_optimisation_takes_a_whole_number_of_iterations() {
        let engine = OpenSim::default();
        assert_eq!(engine.max_iterations, MAX_ITERATIONS);
        assert_eq!(SETTINGS[2].default, MAX_ITERATIONS.to_string());
        assert!(engine.with_setting("max-iterations", "200").is_ok());
        for bad in ["0", "1.5", "-3", "1e6", "many"] {
            let e = engine.with_setting("max-iterations", bad).err().unwrap();
            assert!(e.to_string().contains("[1, 100000]"), "{bad}: {e}");
        }
    }
}
