//! The muscles as a MuJoCo engine plugin, for the exported MJCF
//! (docs/backends.md, "Exporting the limb"): `trilimb.muscles`, a passive-
//! force plugin whose instance holds the scenario's text and the constant
//! activations. It adds the forces the engine's passive callback adds
//! ([`Forces`], the same code), so the file moves in MuJoCo's own programs
//! (`simulate`, `python -m mujoco.viewer`, `mujoco.MjModel`) as the engine
//! moves it once the plugin library is loaded
//! (`mujoco.mj_loadPluginLibrary`; the crate `mujoco-plugin/` builds it).
//!
//! The muscles' internal states (a Hill fibre's length, an activation) are
//! the plugin's state (`plugin_state`), stepped as the engine steps them:
//! the first forward pass after a step (or a reset) begins the next
//! ([`Forces::begin_step`]: the rates there), and MuJoCo's `advance`
//! after the step ends it (explicit Euler over the model's timestep). The
//! first forward pass after a reset sets them to the muscles' rest states
//! at the posture it finds, as a run of the engine begins.
//!
//! Where a joint leaves its muscles' range the engine ends the run; the
//! plugin cannot, so it adds nothing there and warns once (MuJoCo's
//! `mju_warning`).

use super::callback::Forces;
use crate::scenario::Scenario;
use crate::schedule::Segment;
use crate::{Backend, LimbModel};
use mujoco_rs::mujoco_c::{
    mj_getPluginConfig, mjData, mjModel, mjp_defaultPlugin, mjp_registerPlugin, mjpPlugin,
    mjtPluginCapabilityBit, mjtStage, mju_warning,
};
use std::cell::Cell;
use std::f64::consts::PI;
use std::ffi::{CStr, CString, c_char, c_int};

/// The plugin's name in MJCF (`<plugin plugin="trilimb.muscles">`).
pub const PLUGIN: &str = "trilimb.muscles";

const NAME: &CStr = c"trilimb.muscles";
/// Its configuration: the scenario's TOML text, and one activation per
/// muscle (numbers separated by spaces).
const ATTRIBUTES: [&CStr; 2] = [c"scenario", c"activation"];

/// One instance's limb, its forces and its activations, for one `mjData`.
struct Instance {
    // Declared before `model`, so dropped first: it borrows it.
    forces: Forces<'static>,
    seg: Segment,
    warned: Cell<bool>,
    /// Whether the muscles' states were set since the last reset.
    started: Cell<bool>,
    /// Whether the next forward pass begins a step.
    fresh: Cell<bool>,
    _model: Box<LimbModel>,
}

/// The limb and the activations of instance `instance` of `m`, as its
/// configuration holds them.
fn configured(m: &mjModel, instance: c_int) -> Result<(LimbModel, Vec<f64>), String> {
    let config = |key: &CStr| -> Result<String, String> {
        // SAFETY: `m` is a compiled model and `instance` one of its
        // plugin instances; MuJoCo returns its attribute or null.
        let p = unsafe { mj_getPluginConfig(m, instance, key.as_ptr()) };
        if p.is_null() {
            return Err(format!(
                "the attribute `{}` is missing",
                key.to_string_lossy()
            ));
        }
        Ok(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    };
    let sc = Scenario::from_toml(&config(ATTRIBUTES[0])?, "the plugin's `scenario`")
        .map_err(|e| e.to_string())?;
    let activation = config(ATTRIBUTES[1])?
        .split_whitespace()
        .map(|a| {
            a.parse::<f64>()
                .ok()
                .filter(|a| (0.0..=1.0).contains(a))
                .ok_or_else(|| format!("`activation`: {a} is not a number in [0, 1]"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((sc.model().clone(), activation))
}

impl Instance {
    /// The instance `instance` of `m`: its configuration read and checked
    /// against the model MuJoCo compiled.
    fn new(m: &mjModel, instance: c_int) -> Result<Box<Self>, String> {
        let (model, activation) = configured(m, instance)?;
        let model = Box::new(model);
        // A limb the engine cannot build has none of its forces either.
        super::Mujoco::default()
            .capabilities()
            .check_model(&model)
            .map_err(|e| e.to_string())?;
        if activation.len() != model.n_muscles() {
            return Err(format!(
                "`activation` has {} numbers; the limb has {} muscles",
                activation.len(),
                model.n_muscles()
            ));
        }
        if m.nv as usize != model.n() || m.ntendon as usize != model.spanning().len() {
            return Err(format!(
                "the model has {} joints and {} tendons; the scenario's limb {} and {}",
                m.nv,
                m.ntendon,
                model.n(),
                model.spanning().len()
            ));
        }
        // SAFETY: the model lives in its own box, which `Instance` keeps
        // and drops after `forces` (field order).
        let borrowed: &'static LimbModel = unsafe { &*(model.as_ref() as *const LimbModel) };
        let muscles = activation.len();
        Ok(Box::new(Self {
            forces: Forces::new(borrowed),
            seg: Segment {
                t0: 0.0,
                t1: f64::INFINITY,
                a0: activation,
                slope: vec![0.0; muscles],
            },
            warned: Cell::new(false),
            started: Cell::new(false),
            fresh: Cell::new(true),
            _model: model,
        }))
    }

    /// The muscles' states in `d`'s `plugin_state`.
    ///
    /// # Safety
    /// `m` and `d` belong together and `instance` is this instance.
    #[allow(clippy::mut_from_ref)]
    unsafe fn states<'d>(&self, m: &mjModel, d: &'d mjData, instance: c_int) -> &'d mut [f64] {
        let n = self.forces.n_states();
        if n == 0 {
            return &mut [];
        }
        // SAFETY: the instance's `nstate` values start at its address.
        unsafe {
            let adr = *m.plugin_stateadr.add(instance as usize) as usize;
            std::slice::from_raw_parts_mut(d.plugin_state.add(adr), n)
        }
    }
}

fn warn(message: &str) {
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    // SAFETY: a NUL-terminated format and its one string argument.
    unsafe { mju_warning(c"%s".as_ptr(), text.as_ptr()) };
}

/// One state per muscle state variable of the configured limb (0 for a
/// configuration `init` will refuse).
unsafe extern "C" fn nstate(m: *const mjModel, instance: c_int) -> c_int {
    std::panic::catch_unwind(|| {
        // SAFETY: MuJoCo passes the model being compiled.
        configured(unsafe { &*m }, instance)
            .map_or(0, |(model, _)| model.muscle_state_layout().0 as c_int)
    })
    .unwrap_or(0)
}

/// The instance of slot `instance` of `d`, if `init` made one.
///
/// # Safety
/// `d` is valid and `instance` one of its plugin instances.
unsafe fn instance_of<'a>(d: *const mjData, instance: c_int) -> Option<&'a Instance> {
    unsafe { (*(*d).plugin_data.add(instance as usize) as *const Instance).as_ref() }
}

/// A reset: the muscles' states are set again by the next forward pass.
unsafe extern "C" fn reset(
    _m: *const mjModel,
    _state: *mut f64,
    data: *mut std::ffi::c_void,
    _instance: c_int,
) {
    // SAFETY: `data` is the instance's slot value, what `init` put there
    // (or null).
    if let Some(inst) = unsafe { (data as *const Instance).as_ref() } {
        inst.started.set(false);
        inst.fresh.set(true);
    }
}

/// The end of a step: the muscles' states stepped over the model's
/// timestep from the rates at the step's start.
unsafe extern "C" fn advance(m: *const mjModel, d: *mut mjData, instance: c_int) {
    // SAFETY: MuJoCo passes a valid model and data; the slot holds this
    // data's instance.
    let (m, d) = unsafe { (&*m, &*d) };
    let Some(inst) = (unsafe { instance_of(d, instance) }) else {
        return;
    };
    if inst.forces.n_states() > 0 && !inst.fresh.replace(true) {
        let states = unsafe { inst.states(m, d, instance) };
        inst.forces.end_step(m.opt.timestep, states);
    }
}

unsafe extern "C" fn init(m: *const mjModel, d: *mut mjData, instance: c_int) -> c_int {
    let made = std::panic::catch_unwind(|| {
        // SAFETY: MuJoCo passes the compiled model.
        Instance::new(unsafe { &*m }, instance)
    });
    match made {
        Ok(Ok(inst)) => {
            // SAFETY: `plugin_data` holds one slot per plugin instance.
            unsafe { *(*d).plugin_data.add(instance as usize) = Box::into_raw(inst) as usize };
            0
        }
        Ok(Err(e)) => {
            warn(&format!("{PLUGIN}: {e}"));
            -1
        }
        Err(_) => {
            warn(&format!(
                "{PLUGIN}: reading its configuration panicked (a bug)"
            ));
            -1
        }
    }
}

unsafe extern "C" fn destroy(d: *mut mjData, instance: c_int) {
    // SAFETY: the slot holds what `init` put there, or 0.
    unsafe {
        let slot = (*d).plugin_data.add(instance as usize);
        if *slot != 0 {
            drop(Box::from_raw(*slot as *mut Instance));
            *slot = 0;
        }
    }
}

unsafe extern "C" fn copy(dest: *mut mjData, m: *const mjModel, src: *const mjData, i: c_int) {
    // A copy of the data gets its own instance (its scratch space is its
    // own); the configuration is the model's, so the same, and so is where
    // the step under way stands.
    unsafe {
        let slot = (*dest).plugin_data.add(i as usize);
        if *slot == 0 || *slot == *(*src).plugin_data.add(i as usize) {
            *slot = 0;
            init(m, dest, i);
        }
        if let (Some(to), Some(from)) = (instance_of(dest, i), instance_of(src, i)) {
            to.started.set(from.started.get());
            to.fresh.set(from.fresh.get());
            to.forces.copy_step(&from.forces);
        }
    }
}

unsafe extern "C" fn compute(m: *const mjModel, d: *mut mjData, instance: c_int, bit: c_int) {
    if bit & mjtPluginCapabilityBit::mjPLUGIN_PASSIVE as c_int == 0 {
        return;
    }
    let body = std::panic::AssertUnwindSafe(|| {
        // SAFETY: as in the engine's passive callback (`callback.rs`):
        // MuJoCo passes a valid model and data whose tendons this forward
        // pass computed, nq = nv = n (checked in `init`), and the slot
        // holds this data's instance.
        let (m, d) = unsafe { (&*m, &mut *d) };
        let Some(inst) = (unsafe { instance_of(d, instance) }) else {
            return;
        };
        if inst.forces.n_states() > 0 {
            let (q, qd) = unsafe { super::callback::coordinates(m, d) };
            let states = unsafe { inst.states(m, d, instance) };
            if !inst.started.replace(true) {
                let theta: Vec<f64> = q.iter().map(|q| PI + q).collect();
                states.copy_from_slice(&inst.forces.rest_states(&theta, &inst.seg.a0));
            }
            if inst.fresh.replace(false)
                && let Err(k) = inst.forces.begin_step(&inst.seg, d.time, q, qd, states)
                && !inst.warned.replace(true)
            {
                warn(&format!(
                    "{PLUGIN}: the muscles' state {k} has a rate that is not finite at t = {} s (trilimb ends the run there)",
                    d.time
                ));
            }
        }
        if let Err(j) = unsafe { inst.forces.add_to(&inst.seg, m, d) }
            && !inst.warned.replace(true)
        {
            warn(&format!(
                "{PLUGIN}: joint {} left its muscles' range at t = {} s; the muscles add no force outside it (trilimb ends the run there)",
                j + 1,
                d.time
            ));
        }
    });
    if std::panic::catch_unwind(body).is_err() {
        warn(&format!(
            "{PLUGIN}: the forces panicked (a bug); none were added"
        ));
    }
}

/// An attribute value: XML's five characters, and line ends and tabs as
/// character references (which XML keeps, where it turns a raw line end
/// into a space).
fn attribute(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + text.len() / 8);
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

/// The engine's MJCF `xml` of `scenario`'s limb with the plugin's
/// instance at `activation`, and an opening comment saying what it needs.
pub(super) fn with_plugin(xml: &str, scenario: &Scenario, activation: &[f64]) -> String {
    let (head, rest) = xml.split_once('\n').unwrap_or((xml, ""));
    let values: Vec<String> = activation.iter().map(|a| format!("{a:e}")).collect();
    let extension = format!(
        "  <extension>\n    <plugin plugin=\"{PLUGIN}\">\n      <instance name=\"muscles\">\n        \
         <config key=\"activation\" value=\"{}\"/>\n        \
         <config key=\"scenario\" value=\"{}\"/>\n      </instance>\n    </plugin>\n  </extension>\n",
        values.join(" "),
        attribute(scenario.text())
    );
    let rest = match rest.split_once("  <worldbody>") {
        Some((before, after)) => format!("{before}{extension}  <worldbody>{after}"),
        None => rest.to_string(),
    };
    format!(
        "{head}\n  <!-- trilimb's limb `{}` as the mujoco engine builds it (trilimb export;\n       \
         docs/backends.md, \"Exporting the limb\"): bodies, hinge joints (q = θ − π), each\n       \
         spanning muscle's tendon, and the plugin {PLUGIN}, which adds the muscles' forces\n       \
         and the links' damping as the engine's passive callback does, from the scenario's\n       \
         text below at the activations below. Load its library first: build it with\n       \
         `cargo build --release -p trilimb-mujoco-plugin --features mujoco`, then\n       \
         mujoco.mj_loadPluginLibrary(\"target/release/libtrilimb_mujoco_plugin.so\") in\n       \
         Python, or copy it into the mujoco_plugin folder beside MuJoCo's simulate. -->\n{rest}",
        crate::export::xml_escape(scenario.name())
    )
}

/// Registers `trilimb.muscles` with MuJoCo (once per process; the plugin
/// library's constructor calls it).
pub fn register_plugin() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        static mut ATTRS: [*const c_char; 2] = [std::ptr::null(); 2];
        // SAFETY: MuJoCo copies the plugin struct when it registers it; the
        // name and attribute strings are static. This runs once.
        unsafe {
            ATTRS = [ATTRIBUTES[0].as_ptr(), ATTRIBUTES[1].as_ptr()];
            let mut p: mjpPlugin = std::mem::zeroed();
            mjp_defaultPlugin(&mut p);
            p.name = NAME.as_ptr();
            p.nattribute = ATTRIBUTES.len() as c_int;
            p.attributes = std::ptr::addr_of!(ATTRS).cast();
            p.capabilityflags = mjtPluginCapabilityBit::mjPLUGIN_PASSIVE as c_int;
            p.needstage = mjtStage::mjSTAGE_VEL as c_int;
            p.nstate = Some(nstate);
            p.reset = Some(reset);
            p.advance = Some(advance);
            p.init = Some(init);
            p.destroy = Some(destroy);
            p.copy = Some(copy);
            p.compute = Some(compute);
            mjp_registerPlugin(&p);
        }
    });
}
