//! The muscles as a MuJoCo engine plugin, for the exported MJCF
//! (docs/backends.md, "Exporting the limb"): `trilimb.muscles`, a passive-
//! force plugin whose instance holds the scenario's text and the constant
//! activations. It adds the forces the engine's passive callback adds
//! ([`Forces`], the same code), so the file moves in MuJoCo's own programs
//! (`simulate`, `python -m mujoco.viewer`, `mujoco.MjModel`) as the engine
//! moves it once the plugin library is loaded
//! (`mujoco.mj_loadPluginLibrary`; the crate `mujoco-plugin/` builds it).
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
    _model: Box<LimbModel>,
}

impl Instance {
    /// The instance `instance` of `m`: its configuration read and checked
    /// against the model MuJoCo compiled.
    fn new(m: &mjModel, instance: c_int) -> Result<Box<Self>, String> {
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
        let model = Box::new(sc.model().clone());
        // A limb the engine cannot build (Hill muscles) has none of its
        // forces either.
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
            _model: model,
        }))
    }
}

fn warn(message: &str) {
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    // SAFETY: a NUL-terminated format and its one string argument.
    unsafe { mju_warning(c"%s".as_ptr(), text.as_ptr()) };
}

unsafe extern "C" fn nstate(_m: *const mjModel, _instance: c_int) -> c_int {
    0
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
    // own); the configuration is the model's, so the same.
    unsafe {
        let slot = (*dest).plugin_data.add(i as usize);
        if *slot == 0 || *slot == *(*src).plugin_data.add(i as usize) {
            *slot = 0;
            init(m, dest, i);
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
        let Some(inst) =
            (unsafe { (*d.plugin_data.add(instance as usize) as *const Instance).as_ref() })
        else {
            return;
        };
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
            p.init = Some(init);
            p.destroy = Some(destroy);
            p.copy = Some(copy);
            p.compute = Some(compute);
            mjp_registerPlugin(&p);
        }
    });
}
