//! `equilibria`: the equilibria at rest of a condition, with their
//! stability (`equilibria --json`, docs/json.md).

use crate::{Result, degrees};
use serde::Serialize;
use trilimb_analysis::equilibria::{
    Equilibrium, SearchSettings, joint_equilibria, limb_equilibria,
};
use trilimb_backends::scenario::Scenario;

/// One equilibrium.
#[derive(Debug, Serialize)]
pub struct EquilibriumRecord {
    /// Joint angles (°).
    pub angles_deg: Vec<f64>,
    /// Whether every eigenvalue has a negative real part.
    pub stable: bool,
    /// `stable_node`, `stable_focus`, `saddle`, `unstable_node`,
    /// `unstable_focus`, `centre` or `degenerate`.
    pub stability: &'static str,
    /// `[re, im]` pairs (1/s), largest real part first.
    pub eigenvalues: Vec<[f64; 2]>,
}

impl From<&Equilibrium> for EquilibriumRecord {
    fn from(e: &Equilibrium) -> Self {
        Self {
            angles_deg: degrees(&e.theta),
            stable: e.is_stable(),
            stability: e.stability.as_str(),
            eigenvalues: e.eigenvalues.iter().map(|l| [l.re, l.im]).collect(),
        }
    }
}

/// The equilibria of one condition.
#[derive(Debug, Serialize)]
pub struct EquilibriaRecord {
    /// The scenario's name.
    pub scenario: String,
    /// The condition's name.
    pub condition: String,
    /// `bracket` (one joint: every root of the torque balance) or
    /// `deflated_newton` (the limb: multi-start Newton with deflation).
    pub method: &'static str,
    /// Newton starts (0 for `bracket`).
    pub starts: usize,
    /// Stable equilibria found.
    pub stable_count: usize,
    /// Other equilibria found.
    pub unstable_count: usize,
    /// Stable equilibria first, then the others.
    pub equilibria: Vec<EquilibriumRecord>,
}

/// Every condition's equilibria (`equilibria --json` without `--condition`).
#[derive(Debug, Serialize)]
pub struct AllConditions {
    /// The scenario's name.
    pub scenario: String,
    /// One record per condition, in the scenario's order.
    pub conditions: Vec<EquilibriaRecord>,
}

/// `equilibria`'s options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct EquilibriaOptions {
    /// Only this condition (default: every condition).
    #[arg(long)]
    pub condition: Option<String>,
}

impl crate::options::Options for EquilibriaOptions {
    const COMMAND: &'static str = "equilibria";
}

/// `equilibria --json`: one condition's record, or every condition's.
#[derive(Debug, Serialize)]
#[serde(untagged)]
pub enum EquilibriaOutput {
    /// With `--condition`.
    One(EquilibriaRecord),
    /// Without.
    All(AllConditions),
}

impl EquilibriaOptions {
    /// The record these options ask for.
    pub fn record(&self, sc: &Scenario) -> Result<EquilibriaOutput> {
        Ok(match &self.condition {
            Some(c) => EquilibriaOutput::One(record(sc, c)?),
            None => EquilibriaOutput::All(all_conditions(sc)?),
        })
    }
}

/// The equilibria of `condition` (its activations at t = 0).
pub fn record(sc: &Scenario, condition: &str) -> Result<EquilibriaRecord> {
    let c = sc.condition(condition)?;
    let act = c.schedule.at(0.0);
    let (method, starts, list) = if sc.model().n() == 1 {
        let mut eq = joint_equilibria(sc.model(), &act)?;
        eq.sort_by_key(|e| !e.is_stable());
        ("bracket", 0, eq)
    } else {
        let s = SearchSettings::default();
        let set = limb_equilibria(sc.model(), &act, &s)?;
        ("deflated_newton", s.starts, set.all().cloned().collect())
    };
    let stable_count = list.iter().filter(|e| e.is_stable()).count();
    Ok(EquilibriaRecord {
        scenario: sc.name().to_string(),
        condition: condition.to_string(),
        method,
        starts,
        stable_count,
        unstable_count: list.len() - stable_count,
        equilibria: list.iter().map(EquilibriumRecord::from).collect(),
    })
}

/// The equilibria of every condition.
pub fn all_conditions(sc: &Scenario) -> Result<AllConditions> {
    Ok(AllConditions {
        scenario: sc.name().to_string(),
        conditions: sc
            .conditions()
            .iter()
            .map(|c| record(sc, &c.name))
            .collect::<Result<_>>()?,
    })
}
